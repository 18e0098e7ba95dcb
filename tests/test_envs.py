"""The Gymnasium env and vector env: API conformance, the loop's dynamics, and registration."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import spill_hls  # noqa: F401  (registers the env)
from spill_hls.controllers.baselines import OpenLoop
from spill_hls.envs import ENV_ID, SpillEnv, SpillVectorEnv
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig


def test_check_env_passes():
    check_env(SpillEnv(clip=5.0, history=4), skip_render_check=True)


def test_episode_is_430_steps_with_sdf_equal_to_the_loop():
    env = SpillEnv()
    obs, info = env.reset(seed=7)
    assert info["spill"] == 7 and obs.shape == (1,) and obs[0] == 1.0
    steps, rewards = 0, []
    terminated = False
    while not terminated:
        obs, r, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        rewards.append(r)
        steps += 1
        assert not truncated
    assert steps == SpillConfig().cycles == 430
    with torch.no_grad():
        ref = run_loop(OpenLoop(), SpillBatch.draw([7], SpillConfig(), dtype=torch.float64))
    assert info["sdf"] == pytest.approx(float(ref.sdf[0]), rel=1e-12)
    assert np.mean(rewards) == pytest.approx(-float((ref.intensity - 1).abs().mean()), rel=1e-9)
    with pytest.raises(RuntimeError):
        env.step(np.zeros(1, dtype=np.float32))


def test_action_space_follows_clip_and_rail():
    assert SpillEnv(clip=3.0).action_space.high[0] == pytest.approx(3.0)
    assert SpillEnv().action_space.high[0] == pytest.approx(80.0)
    with pytest.raises(ValueError):
        SpillEnv(history=0)


def test_control_changes_the_spill():
    env = SpillEnv()
    env.reset(seed=3)
    obs, *_ = env.step(np.array([0.0], dtype=np.float32))
    obs_a, *_ = env.step(np.array([5.0], dtype=np.float32))
    env.reset(seed=3)
    env.step(np.array([0.0], dtype=np.float32))
    obs_b, *_ = env.step(np.array([-5.0], dtype=np.float32))
    for _ in range(3):
        obs_a, *_ = env.step(np.zeros(1, dtype=np.float32))
    assert obs_a[0] != obs_b[0]


def test_vector_env_matches_single_envs_and_autoresets():
    venv = SpillVectorEnv(num_envs=3, history=2)
    obs, info = venv.reset(seed=[11, 12, 13])
    assert obs.shape == (3, 2)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-2, 2, size=(430, 3, 1)).astype(np.float32)
    for k in range(430):
        obs, r, term, trunc, info = venv.step(actions[k])
    assert term.all() and "sdf" in info
    single = SpillEnv(history=2)
    single.reset(seed=12)
    for k in range(430):
        o1, r1, t1, _, i1 = single.step(actions[k, 1])
    assert np.allclose(o1, obs[1]) and i1["sdf"] == pytest.approx(info["sdf"][1], rel=1e-12)
    obs, r, term, trunc, info = venv.step(actions[0])  # next-step autoreset
    assert not term.any() and (r == 0).all() and np.all(obs == 1.0)


def test_registered_id_makes_both():
    assert ENV_ID in gym.registry
    env = gym.make(ENV_ID, clip=5.0)
    obs, _ = env.reset(seed=1)
    assert env.action_space.shape == (1,)
    venv = gym.make_vec(ENV_ID, num_envs=4, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (4, 1)
