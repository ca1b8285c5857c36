"""The Gymnasium environment over the plant (paper's execution loop)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from uamcts.pouring.env import ENV_ID, PouringEnv, register_envs
from uamcts.pouring.plant import PlantConfig

QUIET = PlantConfig(noise=False)


def test_env_checker_passes() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # advice on non-normalised Box bounds, not errors
        check_env(PouringEnv())
        check_env(PouringEnv(render_mode="ansi"))


def test_register_is_idempotent_and_make_works() -> None:
    assert ENV_ID == "uamcts/Pouring-v0"
    register_envs()
    register_envs()
    assert ENV_ID in gym.registry
    env = gym.make(ENV_ID, tolerance=3.0, max_actions=4)
    obs, info = env.reset(seed=0)
    assert obs.shape == (2,) and obs.dtype == np.float32
    assert info["tolerance"] == 3.0
    env.close()


def test_spaces_follow_the_plant() -> None:
    env = PouringEnv(QUIET)
    plant = env.plant
    assert np.allclose(env.action_space.low, [plant.alpha_range[0], plant.d_range[0]])
    assert np.allclose(env.action_space.high, [plant.alpha_range[1], plant.d_range[1]])
    assert env.observation_space.dtype == np.float32
    assert env.observation_space.high[0] == pytest.approx(QUIET.receiver.brim_level_pct)


def test_reset_draws_x_ref_in_range_or_takes_it_from_options() -> None:
    env = PouringEnv(x_ref_range=(30.0, 40.0))
    refs = [env.reset(seed=s)[0][1] for s in range(30)]
    assert min(refs) >= 30.0 and max(refs) <= 40.0 and np.std(refs) > 1.0
    obs, info = env.reset(options={"x_ref": 55.0})
    assert obs[1] == pytest.approx(55.0) and info["x_ref"] == 55.0
    assert info["true_level_pct"] == 0.0


def test_reset_is_deterministic_for_a_seed() -> None:
    def episode(seed: int) -> list[float]:
        env = PouringEnv()
        obs, _ = env.reset(seed=seed)
        out = [float(obs[0]), float(obs[1])]
        obs, _ = env.reset(seed=seed, options={"x_ref": 97.0})
        out.append(float(obs[0]))
        for _ in range(3):
            obs, *_ = env.step(np.array([2.0, 0.5], dtype=np.float32))
            out.append(float(obs[0]))
        return out

    assert episode(3) == episode(3)
    assert episode(3) != episode(4)


def test_terminates_on_reaching_the_band_with_reward_one() -> None:
    env = PouringEnv(QUIET)
    # (1.75, 0.6) from a full bottle pours to about 19.5 %: inside 20 +- 2.5
    env.reset(options={"x_ref": 20.0})
    _obs, reward, terminated, truncated, info = env.step(np.array([1.75, 0.6]))
    assert abs(info["true_level_pct"] - 20.0) <= 2.5
    assert terminated and not truncated
    assert reward == 1.0 and info["success"]


def test_overshoot_terminates_with_reward_zero() -> None:
    env = PouringEnv(QUIET)
    env.reset(options={"x_ref": 20.0})
    obs, reward, terminated, _truncated, info = env.step(np.array([2.25, 1.5]))
    assert obs[0] > 22.5
    assert terminated and reward == 0.0 and not info["success"]


def test_below_the_band_continues_then_truncates() -> None:
    env = PouringEnv(QUIET, max_actions=2)
    env.reset(options={"x_ref": 80.0})
    obs, reward, terminated, truncated, _ = env.step(np.array([1.5, 0.1]))
    assert not terminated and not truncated and reward == 0.0
    assert obs[0] < 80.0 - 2.5
    obs, reward, terminated, truncated, _ = env.step(np.array([1.5, 0.1]))
    assert truncated and not terminated and reward == 0.0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([1.5, 0.1]))


def test_termination_rule_follows_the_measured_level() -> None:
    env = PouringEnv(max_actions=20)
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        x_ref = float(obs[1])
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(np.array([1.75, 0.3]))
            level = float(obs[0])
            assert terminated == (level >= x_ref - env.tolerance - 1e-4)
            assert reward == (1.0 if terminated and level <= x_ref + env.tolerance + 1e-4 else 0.0)
            done = terminated or truncated


@pytest.mark.parametrize(
    "action",
    [
        np.array([3.0, 0.5]),
        np.array([2.0, 5.0]),
        np.array([np.nan, 0.5]),
        np.array([2.0, 0.5, 1.0]),
        "pour",
    ],
)
def test_invalid_actions_are_refused_before_the_plant_moves(action: object) -> None:
    env = PouringEnv()
    env.reset(seed=0)
    before = env.plant.state
    with pytest.raises(ValueError, match="action"):
        env.step(action)
    assert env.plant.state == before


def test_float32_round_off_at_the_bounds_is_accepted() -> None:
    env = PouringEnv(QUIET)
    env.reset(options={"x_ref": 90.0})
    env.step(env.action_space.high)
    env.step(env.action_space.low)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"tolerance": 0.0}, "tolerance"),
        ({"max_actions": 0}, "max_actions"),
        ({"x_ref_range": (60.0, 40.0)}, r"x_ref_range\[1\]"),
        ({"x_ref_range": (-5.0, 40.0)}, r"x_ref_range\[0\]"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_constructor_validation_names_the_parameter(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        PouringEnv(**kwargs)  # type: ignore[arg-type]


def test_option_x_ref_is_validated() -> None:
    env = PouringEnv()
    with pytest.raises(ValueError, match="x_ref"):
        env.reset(options={"x_ref": 150.0})


def test_render_ansi() -> None:
    env = PouringEnv(render_mode="ansi")
    env.reset(seed=1)
    text = env.render()
    assert isinstance(text, str) and "x_ref" in text
    assert PouringEnv().render() is None
