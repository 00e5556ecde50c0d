"""Env overhead work: the optimised step computes exactly what it did; PyBullet loads lazily; the CUDA paths.

The recorded SHA-256 fingerprints of every key of short rollouts (PyBullet and twin backends, all
three scenario kinds, two maps each, clipped random actions, episode ends and a partial reset) are in
``tests/data/env_rollout_fingerprints.json``, recorded on the code of commit 07911b7 (before the
env-overhead work) with

    git archive 07911b7 quasinav | tar -x -C /tmp/base
    PYTHONPATH=/tmp/base python tests/test_env_overhead.py > tests/data/env_rollout_fingerprints.json

They are bit-level: they hold only on the platform they were recorded on (``recorded_with``: the torch,
pybullet, numpy and scipy versions and torch's CPU kernel capability; the test skips on any other, naming the
difference); re-record them only for a deliberate change of what the env computes, or on a new platform with
code whose rollouts matched the old fingerprints on the old one. Re-recorded since, with the same command on the
working tree: for the step-energy fix (speed along the slope, not its horizontal projection: only the ``energy``
keys changed), and on 2026-12-21 on a new VM (AMD EPYC, AVX2, numpy 2.4.6, scipy 1.17.1) where the unchanged
code's twin and PyBullet rollouts differed in their floats from every recorded key but the actions and flags
(the code had matched them bit for bit on the previous VM, where CI passed).
The CUDA tests (twin on ``cuda`` against the CPU twin, with the features, ``scripts/gpu_check.py``) skip
without a CUDA device; ``scripts/gpu_check.py --device cpu`` runs in a slow test.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from quasinav.terrain import make_scenario

def platform() -> dict[str, str]:
    """What the fingerprints' floats depend on besides the code."""
    return {**{name: importlib.metadata.version(name) for name in ("torch", "pybullet", "numpy", "scipy")},
            "cpu_capability": torch.backends.cpu.get_cpu_capability()}


CASES = {  # name: (backend, scenario kind, num_envs)
    "husky-undulating": ("husky", "undulating", 4),
    "husky-hill": ("husky", "hill", 3),
    "husky-directional": ("husky", "directional", 3),
    "twin-undulating": ("twin", "undulating", 8),
    "twin-directional": ("twin", "directional", 8),
}
STEPS = 90


def make_env(backend: str, kind: str, num_envs: int, **kwargs):
    from quasinav.envs import HuskyTerrainEnv, TwinTerrainEnv

    maps = [make_scenario(kind, seed, size=64, start_goal_offset=1.5, n_rocks=4, hill_height=2.5, hill_sigma=2.0)
            for seed in (0, 1)]
    cls = HuskyTerrainEnv if backend == "husky" else TwinTerrainEnv
    return cls(maps, num_envs=num_envs, seed=3, max_steps=40, start_yaw_noise=0.6, **kwargs)


def play(env, steps: int = STEPS) -> TensorDict:
    """``steps`` steps of clipped-random actions via ``step_and_maybe_reset``, a partial reset at step 7."""
    g = torch.Generator().manual_seed(0)
    n = env.batch_size[0]
    td, out = env.reset(), []
    for t in range(steps):
        td["action"] = torch.rand(n, 2, generator=g) * torch.tensor([1.0, 1.6]) - torch.tensor([-0.4, 0.8])
        step, td = env.step_and_maybe_reset(td)
        out.append(step.clone())
        if t == 7:
            td["_reset"] = (torch.arange(n) % 2 == 1)[:, None]
            td = env.reset(td)
    return torch.stack(out)


def fingerprint(rollout: TensorDict) -> dict[str, str]:
    """SHA-256 (first 16 hex digits) of each key's dtype, shape and bytes."""
    out = {}
    for key in sorted(rollout.keys(True, True), key=str):
        value = rollout[key].contiguous()
        digest = hashlib.sha256(f"{value.dtype} {tuple(value.shape)}".encode() + value.numpy().tobytes())
        out["/".join(key) if isinstance(key, tuple) else key] = digest.hexdigest()[:16]
    return out


def record() -> dict[str, dict[str, str]]:
    prints = {"recorded_with": platform()}
    for name, case in CASES.items():
        env = make_env(*case)
        prints[name] = fingerprint(play(env))
        env.close()
    return prints


RECORDED = Path(__file__).parent / "data" / "env_rollout_fingerprints.json"


@pytest.mark.parametrize("name", list(CASES))
def test_rollout_is_bit_identical_to_the_recorded_one(name):
    recorded = json.loads(RECORDED.read_text())
    other = {k: f"{v} (recorded with {recorded['recorded_with'].get(k)})" for k, v in platform().items()
             if recorded["recorded_with"].get(k) != v}
    if other:
        pytest.skip(f"the fingerprints are bit-level and this platform differs: {other}")
    env = make_env(*CASES[name])
    got = fingerprint(play(env))
    env.close()
    assert got == recorded[name]


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_map_stack_lookups_match_the_terrain_maps(dtype):
    """The batched nearest-cell index and inner-bounds test against the numpy TerrainMap, on three maps."""
    from quasinav.envs import MapStack

    scenarios = [make_scenario("directional", seed, size=48) for seed in range(3)]
    stack = MapStack(scenarios)
    x_min, x_max, y_min, y_max = stack.extent
    g = torch.Generator().manual_seed(0)
    xy = torch.rand(3, 400, 2, generator=g, dtype=dtype) * (x_max - x_min + 4) + x_min - 2  # some off the map
    xy[:, :4] = torch.tensor([[x_min, y_min], [x_max, y_max], [x_min + 2, y_max - 2], [0.0, 0.0]], dtype=dtype)
    ids = torch.arange(3)[:, None].expand(3, 400)
    for k, sc in enumerate(scenarios):
        x, y = xy[k, :, 0].double().numpy(), xy[k, :, 1].double().numpy()
        for name in ("classes", "friction", "grain"):
            field = sc.grain if name == "grain" else getattr(sc.terrain, name)
            expected = torch.as_tensor(sc.terrain.sample(field, x, y)).to(stack.fields[name].dtype)
            assert torch.equal(stack.cell(name, xy, ids)[k], expected), name
        for margin in (0.0, 2.0):
            expected = torch.as_tensor(sc.terrain.in_bounds(x, y, margin))
            assert torch.equal(stack.inside(xy[k], margin), expected)
    with pytest.raises(ValueError, match="'friction'"):
        stack.cell("friction")


def run_python(code: str) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter at the repository root (so it imports this checkout)."""
    proc = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).parents[1], capture_output=True, text=True,
                          env={**os.environ, "WANDB_MODE": "disabled"}, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc


def test_twin_only_import_loads_no_pybullet_and_prints_nothing():
    proc = run_python("import sys, quasinav.envs\n"
                      "from quasinav.envs import TwinTerrainEnv\n"
                      "TwinTerrainEnv('hill', num_envs=2).rollout(2)\n"
                      "assert 'pybullet' not in sys.modules, sorted(m for m in sys.modules if 'bullet' in m)")
    assert proc.stdout == "" and proc.stderr == ""


def test_pybullet_names_and_gym_ids_load_on_first_use():
    proc = run_python("import sys, gymnasium, quasinav.envs\n"
                      "assert 'pybullet' not in sys.modules\n"
                      "from quasinav.envs import HuskyTerrainEnv, HuskyWorld, PhysicsSettings\n"
                      "from quasinav.envs import make_parallel_husky_env\n"
                      "from quasinav.envs.husky_pybullet import HuskyTerrainEnv as defined\n"
                      "assert HuskyTerrainEnv is defined and 'pybullet' in sys.modules\n"
                      "env = gymnasium.make('QuasiNav/Directional-v0', max_steps=2)\n"
                      "obs, _ = env.reset(seed=0)\n"
                      "print(obs['pose'].shape)")
    assert proc.stdout == "(4,)\n" and "pybullet build time" in proc.stderr


def test_unknown_name_is_an_attribute_error():
    import quasinav.envs

    with pytest.raises(AttributeError, match="HuskyTerrainEnvv"):
        quasinav.envs.HuskyTerrainEnvv


def run_gpu_check(*args: str) -> list[str]:
    """The ``name: value`` lines that ``scripts/gpu_check.py`` prints (torchrl's log lines left out)."""
    proc = run_python(f"import sys; sys.path.insert(0, 'scripts'); import gpu_check; gpu_check.main({list(args)!r})")
    return [line for line in proc.stdout.splitlines() if re.fullmatch(r"\w+: .+", line)]


@pytest.mark.slow
def test_gpu_check_runs_on_the_cpu():
    lines = run_gpu_check("--device", "cpu", "--num-envs", "64", "--max-steps", "10", "--seconds", "0.5")
    values = dict(line.split(": ", 1) for line in lines)
    assert lines[-1].startswith("twin_cpu_steps_per_s_64: ")
    assert float(values["twin_cpu_steps_per_s_64"]) > 0 and float(values["train_frames_per_s_cpu_64"]) > 0
    assert 64 <= int(values["train_iteration_frames"]) <= 64 * 10


needs_cuda = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")


@needs_cuda
@pytest.mark.parametrize("kind", ["undulating", "directional"])
def test_twin_on_cuda_follows_the_cpu_twin(kind):
    """Same episodes and actions (episode ends and a partial reset included) on both devices: float32 kernels
    differ in the last bits, so values agree to 1e-3 and the nearest-cell patches in all but a few samples."""
    on_cuda = play(make_env("twin", kind, 8, device="cuda"), steps=20)
    on_cpu = play(make_env("twin", kind, 8), steps=20)
    assert on_cuda.device.type == "cuda"
    for key in on_cpu.keys(True, True):
        got, expected = on_cuda[key].cpu(), on_cpu[key]
        if (key if isinstance(key, str) else key[-1]) in ("class_patch", "obstacle_patch"):
            assert (got != expected).float().mean() <= 1e-3, key
        elif expected.is_floating_point():
            torch.testing.assert_close(got, expected, rtol=1e-3, atol=1e-3, msg=str(key))
        else:
            assert torch.equal(got, expected), key


@needs_cuda
def test_twin_with_features_on_cuda():
    from torchrl.envs import TransformedEnv
    from torchrl.envs.utils import check_env_specs

    from quasinav.transforms import TerrainFeatures

    base = make_env("twin", "hill", 4, device="cuda")
    env = TransformedEnv(base, TerrainFeatures.for_env(base))
    check_env_specs(env)
    rollout = play(env, steps=12)
    features = rollout["next", env.transform.out_keys[0]]
    assert features.device.type == "cuda" and torch.isfinite(features).all()


@needs_cuda
@pytest.mark.slow
def test_gpu_check_runs_on_cuda():
    lines = run_gpu_check("--num-envs", "256", "--max-steps", "10", "--seconds", "0.5")
    assert lines[-1].startswith("twin_cuda_steps_per_s_256: ") and float(lines[-1].split(": ")[1]) > 0


if __name__ == "__main__":
    print(json.dumps(record(), indent=4))
