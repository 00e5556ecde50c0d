"""The gymnasium registration of the three QuasiNav scenarios."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import quasinav.envs  # noqa: F401  (registers the ids)
from quasinav.envs.gym_env import GYM_IDS, INFO_KEYS, QuasiNavGymEnv


@pytest.mark.parametrize("gym_id", sorted(GYM_IDS))
def test_registered_and_steps(gym_id):
    env = gymnasium.make(gym_id, max_steps=3)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert float(info["cost"]) == 0.0
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and np.isfinite(reward)
        assert set(INFO_KEYS) <= set(info)
        if terminated or truncated:
            break
    assert terminated or truncated  # max_steps=3 truncates at the latest on step 3
    env.close()


def test_passes_the_gymnasium_checker_and_is_seeded():
    env = gymnasium.make("QuasiNav/Hill-v0", max_steps=5).unwrapped
    with warnings.catch_warnings():  # the checker's advice on unbounded / physical-unit spaces
        warnings.simplefilter("ignore", UserWarning)
        check_env(env, skip_render_check=True)
    a = np.array([0.5, 0.3], np.float32)
    env.reset(seed=4)
    first = env.step(a)[0]["pose"]
    env.reset(seed=4)
    np.testing.assert_array_equal(env.step(a)[0]["pose"], first)


def test_rgb_render_is_a_camera_image():
    env = gymnasium.make("QuasiNav/Undulating-v0", render_mode="rgb_array", max_steps=3)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not a blank image
    with pytest.raises(ValueError, match="render_mode"):
        QuasiNavGymEnv("hill", render_mode="human")
