# Offline unless WANDB_MODE says otherwise (wandb with a key but no network blocks ~100 s).
backend: wandb
mode: ${oc.env:WANDB_MODE,offline}
project: quasinav
group: ${experiment}/${hydra:runtime.choices.scenario}/${hydra:runtime.choices.ablation}
tags:
  - ${hydra:runtime.choices.scenario}
  - ${hydra:runtime.choices.algo}
  - ${hydra:runtime.choices.ablation}
