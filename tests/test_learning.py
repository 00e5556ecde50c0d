"""The main job's agent against a uniformly random policy on the hill, on a reduced budget (slow, ~2-3 min).

The budget: conf/experiment/demo.yaml (15 iterations of 32 twin envs, evaluated in PyBullet) cut to 3
iterations and evaluated in the twin, on the same 10 held-out hill episodes for both policies. Measured on one
torch thread (torch 2.13 CPU, 2-core VM, 68 s): the agent reaches the goal within the safety limit in 10 of 10
episodes (training success 59%, 88%, 94% by iteration), the random policy in 0 of 10, which drives off or stalls.
At 16 envs it fails: the terrain-aware quasimetric's 200 minibatches on the first ~8k transitions give routes
that lose the goal (training success 69%, 0%, 6%), so the test keeps the main job's 32 envs. Most of the success
comes from the pure-pursuit prior along the planned safe route: this test guards the train -> evaluate ->
compare pipeline, the prior and the planner, not what the updates add.

Margin: a gap of at least 0.5 (5 of 10 episodes). At a per-episode success of 0.9 (the lowest measured)
the agent scores 5 or more of 10 with probability 1 - 1.5e-4; a smaller gap means it no longer reliably
reaches the goal, or the random policy does.
"""

import json

import pytest

from quasinav.cli.demo import main

BUDGET = ["iterations=3", "eval.episodes=10", "eval.backend=twin"]


@pytest.mark.slow
def test_main_job_agent_beats_a_random_policy_on_the_hill(tmp_path):
    main(["--out", str(tmp_path), *[arg for override in BUDGET for arg in ("--override", override)]])
    summary = json.loads((tmp_path / "summary.json").read_text())
    learned, random = summary["learned"]["success_rate"], summary["random"]["success_rate"]
    assert learned - random >= 0.5, f"success rate {learned} (agent) vs {random} (random)"
    for run in ("run", "random"):  # both on the same held-out episodes, in the twin
        record = json.loads((tmp_path / run / "eval.json").read_text())
        assert record["backend"] == "twin" and record["episodes"] == 10
