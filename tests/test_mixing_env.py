"""The Gymnasium environment of the mixing task, uamcts/Mixing-v0."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from uamcts.mixing.env import MIXING_ENV_ID, MixingEnv
from uamcts.mixing.plant import MixingPlantConfig
from uamcts.pouring.plant import PlantConfig


def test_passes_the_gymnasium_checker():
    check_env(MixingEnv(), skip_render_check=True)


def test_registered_and_seeded_targets_are_reachable():
    env = gym.make(MIXING_ENV_ID)
    obs1, info1 = env.reset(seed=3)
    obs2, _ = env.reset(seed=3)
    np.testing.assert_array_equal(obs1, obs2)
    assert 20.0 <= info1["x_ref"] <= 80.0 and 0.0 <= info1["y_ref"] <= 10.0


def test_an_episode_ends_with_success_inside_the_box():
    env = MixingEnv(MixingPlantConfig(water=PlantConfig(noise=False), dye=PlantConfig(noise=False)))
    env.reset(seed=0, options={"x_ref": 50.0, "y_ref": 5.0})
    done, info, reward = False, {}, 0.0
    k = 0
    while not done:
        _, reward, term, trunc, info = env.step((k % 2, np.array([2.0, 0.5])))
        done = term or trunc
        k += 1
    # two equal pours, water then dye: level 47.5 %, concentration exactly 5 g/l
    assert k == 2 and info["success"] and reward == 1.0
    assert info["true_concentration"] == pytest.approx(5.0)


def test_an_empty_bottle_ends_the_episode_and_says_so():
    cfg = MixingPlantConfig(dye=PlantConfig(initial_volume_ml=120.0))
    env = MixingEnv(cfg, x_ref_range=(40.0, 40.0))
    env.reset(seed=0, options={"x_ref": 40.0, "y_ref": 1.0})
    env.step((1, np.array([2.25, 1.5])))  # drains the small dye bottle
    _, reward, term, trunc, info = env.step((1, np.array([2.25, 1.5])))
    assert info["empty_bottle"] and term and not trunc and reward == 0.0


def test_unreachable_targets_are_refused():
    env = MixingEnv()
    with pytest.raises(ValueError, match="y_ref must be in"):
        env.reset(options={"x_ref": 50.0, "y_ref": 11.0})
    with pytest.raises(ValueError, match="bottle must be an integer"):
        env.reset(seed=0)
        env.step((2, np.array([2.0, 0.5])))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="alpha must be in"):
        env.step((0, np.array([3.0, 0.5])))
    assert env.step((0, np.array([2.0, 0.5])))[4]["k"] == 1  # the refused action did not count
