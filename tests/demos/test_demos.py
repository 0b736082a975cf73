"""Learning from demonstrations: pretraining on expert driving makes the agent act like it."""

import json

import numpy as np
import pytest
import torch

from pixeldrive.config import load_config
from pixeldrive.controllers import sim_controller
from pixeldrive.data import record, writer_for_env
from pixeldrive.demos import action_agreement, demo_memory, load_demonstrations, pretrain
from pixeldrive.envs import RaceEnv
from pixeldrive.envs.factory import make_env
from pixeldrive.train import Trainer, build_agent

SMALL = {"network.width": 0.25, "network.features": 64, "network.hidden": 64,
         "env.size": 64, "env.track_seeds": "oval", "env.eval_track_seeds": "oval",
         "replay_memory.memory_size": 4000, "replay_memory.sample_size": 32}


@pytest.fixture(scope="module")
def expert_dataset(tmp_path_factory):
    path = tmp_path_factory.mktemp("demos") / "expert"
    env = RaceEnv(track_seed="oval", size=64, start="random", max_steps=150)
    writer = writer_for_env(path, env, source="sim")
    record(env, sim_controller("expert", env, 0), 3, writer, seed=0)
    return path


@pytest.mark.parametrize("preset", ["ddqn", "td3"])
def test_pretraining_raises_action_agreement_on_held_out_episodes(expert_dataset, preset):
    cfg = load_config(preset, SMALL)
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
    # seeded as the Trainer seeds it: the weights must not depend on which tests ran before
    # (a rare untrained network already agrees with the expert on 80 % of the controls)
    torch.manual_seed(cfg.seed)
    agent = build_agent(cfg, env, "cpu")
    table = getattr(env, "table", None) if cfg.discrete else None
    demos = load_demonstrations(str(expert_dataset), env.observation_space.shape, table)
    train, held_out = demos.split(held_out_episodes=1)
    assert len(train) > 0 and len(held_out) > 0
    assert not set(train.episodes.tolist()) & set(held_out.episodes.tolist())
    before = action_agreement(agent, held_out, table)
    memory = demo_memory(train, env.observation_space.shape, cfg.discrete, 1, 0.99, 0)
    pretrain(agent, memory, updates=250, batch_size=32, margin=0.8)
    after = action_agreement(agent, held_out, table)
    assert after["mean"] > before["mean"] + 0.15, (before, after)
    assert after["all"] >= before["all"]


def test_discrete_demonstrations_map_to_the_nearest_action(expert_dataset):
    cfg = load_config("dqn", SMALL)
    env = make_env(cfg.env, True, cfg.num_max_steps)
    demos = load_demonstrations(str(expert_dataset), env.observation_space.shape, env.table)
    raw = load_demonstrations(str(expert_dataset), env.observation_space.shape, None)
    assert demos.actions.dtype == np.int64
    for i in range(0, len(demos), 37):
        assert demos.actions[i] == env.index_of(raw.actions[i])
    np.testing.assert_array_equal(demos.controls, raw.actions)


def test_a_run_with_demonstrations_seeds_the_replay_and_reports(expert_dataset, tmp_path):
    cfg = load_config("ddqn", {**SMALL, "demonstrations": {
        "dataset": str(expert_dataset), "pretrain_updates": 20}, "total_steps": 40,
        "start_training_at": 10, "evaluation_samples": 0, "eval_interval": 0})
    trainer = Trainer(cfg, tmp_path / "run")
    seeded = len(trainer.replay)
    assert seeded == trainer.counters.demo_steps > 100
    report = json.loads((tmp_path / "run" / "demonstrations.json").read_text())
    assert report["transitions"] == seeded and report["pretrain_updates"] == 20
    trainer.train()
    assert len(trainer.replay) == seeded + 40


def test_frames_of_another_size_are_refused(expert_dataset):
    with pytest.raises(ValueError, match="frames"):
        load_demonstrations(str(expert_dataset), (4, 128, 128), None)


@pytest.mark.parametrize("preset", ["ddqn", "td3"])
def test_imitation_only_pretraining_leaves_the_value_side_alone(expert_dataset, preset):
    torch.manual_seed(0)
    cfg = load_config(preset, SMALL)
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
    agent = build_agent(cfg, env, "cpu")
    table = getattr(env, "table", None) if cfg.discrete else None
    demos = load_demonstrations(str(expert_dataset), env.observation_space.shape, table)
    memory = demo_memory(demos, env.observation_space.shape, cfg.discrete, 1, 0.99, 0)
    obs = np.stack(demos.obs)

    def imitation_error() -> float:  # what cloning minimises, on the demonstrations
        picked = agent.greedy_actions(obs)
        controls = table[picked] if cfg.discrete else picked
        return float(np.mean((controls - demos.controls) ** 2))

    critic = agent.modules()["critic"] if preset == "td3" else None
    before = {k: v.clone() for k, v in critic.state_dict().items()} if critic else {}
    error = imitation_error()
    pretrain(agent, memory, updates=250, batch_size=32, margin=0.8, td=False)
    assert imitation_error() < 0.8 * error
    if critic is not None:
        # the critic's own layers never see a gradient (a shared encoder learns from cloning)
        heads = [k for k in before if "encoder" not in k]
        assert heads and all(torch.equal(before[k], critic.state_dict()[k]) for k in heads)


def test_a_pretraining_only_run_evaluates_and_saves(expert_dataset, tmp_path):
    cfg = load_config("td3", {**SMALL, "demonstrations": {
        "dataset": str(expert_dataset), "pretrain_updates": 30, "pretrain_td": False,
        "batch_size": 16}, "total_steps": 0, "evaluation_samples": 1, "eval_interval": 0,
        "num_max_steps": 30})
    result = Trainer(cfg, tmp_path / "run").train()
    assert result["steps"] == 0 and result["updates"] == 0
    assert result["last_eval"]["episodes"] == 1
    assert (tmp_path / "run" / "checkpoints").is_dir()
    report = json.loads((tmp_path / "run" / "demonstrations.json").read_text())
    assert report["pretrain_updates"] == 30 and report["pretrain_seconds"] > 0


def test_cloning_continues_during_rl_with_bc_weight(expert_dataset, tmp_path):
    demos = {"dataset": str(expert_dataset), "pretrain_updates": 20, "pretrain_td": False,
             "bc_weight": 2.5}
    cfg = load_config("td3", {**SMALL, "demonstrations": demos, "total_steps": 60,
                              "start_training_at": 20, "training_interval": 1,
                              "evaluation_samples": 0, "eval_interval": 0})
    trainer = Trainer(cfg, tmp_path / "run")
    calls = []
    source = trainer.agent.bc_batches
    trainer.agent.bc_batches = lambda: calls.append(1) or source()
    trainer.train()
    updates = trainer.counters.updates
    assert updates > 10 and len(calls) == updates // cfg.td3.policy_delay
    # a resumed run gets its cloning source back (it is not in the checkpoint)
    resumed = Trainer(cfg.model_copy(update={"total_steps": 80}), tmp_path / "run", resume=True)
    assert resumed.agent.bc_batches is not None and resumed.agent.bc_weight == 2.5


def test_a_pretrained_actor_acts_from_the_first_step_despite_random_start(expert_dataset,
                                                                          tmp_path):
    demos = {"dataset": str(expert_dataset), "pretrain_updates": 10, "pretrain_td": False}
    cfg = load_config("td3", {**SMALL, "demonstrations": demos, "total_steps": 40,
                              "start_training_at": 30, "training_interval": 1,
                              "evaluation_samples": 0, "eval_interval": 0})
    assert cfg.strategy.random_start  # the preset's
    trainer = Trainer(cfg, tmp_path / "run")
    explored = []
    act = trainer.agent.act
    trainer.agent.act = lambda obs, explore: explored.append(explore) or act(obs, explore)
    trainer.train()
    assert explored.count(True) == 40  # the cloned policy, never random controls


def test_bc_weight_is_refused_for_the_dqn_family(expert_dataset):
    from pixeldrive.config import ConfigError

    with pytest.raises(ConfigError, match="bc_weight"):
        load_config("ddqn", {**SMALL, "demonstrations": {"dataset": str(expert_dataset),
                                                         "bc_weight": 1.0}})


def test_random_flip_mirrors_half_of_each_cloning_batch(expert_dataset):
    from pixeldrive.demos import cloning_memory

    cfg = load_config("td3", {**SMALL, "demonstrations.dataset": str(expert_dataset),
                              "replay_memory.random_flip": True})
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
    memory = cloning_memory(build_agent(cfg, env, "cpu"), cfg, env)
    demos = load_demonstrations(str(expert_dataset), env.observation_space.shape, None)
    batch = memory.sample(256)
    flipped = 0
    for obs, action in zip(batch.obs, batch.actions, strict=True):
        # the recorded step whose stack this is, as recorded or mirrored (steer negated)
        same = [i for i, c in enumerate(demos.controls) if np.allclose(np.abs(c), np.abs(action))
                and (np.array_equal(demos.obs[i], obs) or
                     np.array_equal(demos.obs[i][..., ::-1], obs))]
        assert same, "every sample is a recorded step, as it was or mirrored"
        i = same[0]
        if np.array_equal(demos.obs[i][..., ::-1], obs) and not np.array_equal(demos.obs[i], obs):
            np.testing.assert_allclose(action, demos.controls[i] * [-1, 1, 1])
            flipped += 1
    assert 80 < flipped < 176, "about half of a batch is mirrored"


def test_view_shift_is_refused_for_the_dqn_family(expert_dataset):
    from pixeldrive.config import ConfigError

    with pytest.raises(ConfigError, match="view_shift"):
        load_config("ddqn", {**SMALL, "demonstrations": {
            "dataset": str(expert_dataset), "view_shift": {"horizon_row": 0.5}}})


def test_view_shift_reaches_the_cloning_memory(expert_dataset):
    from pixeldrive.demos import cloning_memory

    cfg = load_config("td3", {**SMALL, "demonstrations": {
        "dataset": str(expert_dataset),
        "view_shift": {"horizon_row": 0.4, "max_offset": 0.2, "max_yaw": 0.0,
                       "steer_per_offset": 1.0}}})
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
    memory = cloning_memory(build_agent(cfg, env, "cpu"), cfg, env)
    assert memory.view_shift is not None and memory.view_shift.horizon_row == 0.4
    demos = load_demonstrations(str(expert_dataset), env.observation_space.shape, None)
    recorded = set(np.round(demos.controls[:, 0], 5))
    steer = memory.sample(64).actions[:, 0]
    assert sum(round(float(s), 5) not in recorded for s in steer) > 48, \
        "the steers carry the corrections"


def test_balanced_control_weights_are_inverse_variances_scaled_to_mean_one():
    from pixeldrive.demos import control_weights

    # steer ±0.1 (variance 0.01), accel ±0.2 (0.04), brake never moves (floor 1e-4)
    controls = np.array([[0.1, 0.2, 0.0], [-0.1, -0.2, 0.0]] * 5)
    # 1/var = 100, 25, 10000; their mean 3375
    np.testing.assert_allclose(control_weights("balanced", controls),
                               [100 / 3375, 25 / 3375, 10000 / 3375], rtol=1e-5)
    np.testing.assert_allclose(control_weights((2.0, 1.0, 0.0), controls), [2, 1, 0])


def test_the_cloning_loss_weights_each_control(expert_dataset):
    cfg = load_config("td3", {**SMALL, "demonstrations": {
        "dataset": str(expert_dataset), "control_weights": "balanced"}})
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
    agent = build_agent(cfg, env, "cpu")
    predicted = torch.tensor([[0.1, 0.5, 0.0], [0.0, 0.5, 0.0]])
    target = torch.tensor([[0.0, 0.3, 0.3], [0.0, 0.5, 0.0]])
    # squared errors 0.01, 0.04, 0.09 in the first row, none in the second
    assert agent._cloning_loss(predicted, target).item() == pytest.approx(0.14 / 6)
    agent.bc_control_weights = np.array([2.0, 1.0, 0.0], np.float32)
    assert agent._cloning_loss(predicted, target).item() == pytest.approx(0.06 / 6)

    from pixeldrive.demos import cloning_memory
    cloning_memory(agent, cfg, env)
    demos = load_demonstrations(str(expert_dataset), env.observation_space.shape, None)
    inverse = 1 / np.maximum(demos.controls.var(axis=0), 1e-4)
    np.testing.assert_allclose(agent.bc_control_weights, inverse / inverse.mean(), rtol=1e-5)


@pytest.mark.parametrize("weights, preset, match", [
    ((1.0, -1.0, 1.0), "td3", "≥ 0"), ((0.0, 0.0, 0.0), "td3", "≥ 0"),
    ("balanced", "ddqn", "control_weights")])
def test_bad_control_weights_are_refused(expert_dataset, weights, preset, match):
    from pixeldrive.config import ConfigError

    with pytest.raises(ConfigError, match=match):
        load_config(preset, {**SMALL, "demonstrations": {"dataset": str(expert_dataset),
                                                         "control_weights": weights}})


@pytest.fixture(scope="module")
def two_teacher_dataset(tmp_path_factory):
    """Two episodes by the expert, then one by a 'game' driver (random here)."""
    path = tmp_path_factory.mktemp("demos") / "two"
    env = RaceEnv(track_seed="oval", size=64, start="random", max_steps=40)
    writer = writer_for_env(path, env, source="sim")
    record(env, sim_controller("expert", env, 0), 2, writer, seed=0,
           meta={"controller": "expert"})
    record(env, sim_controller("random", env, 0), 1, writer, seed=5, meta={"controller": "game"})
    writer.close()
    return path


def test_steer_only_episodes_keep_their_steer_and_lose_their_pedals(two_teacher_dataset):
    demos = load_demonstrations(str(two_teacher_dataset), (4, 64, 64), None)
    assert demos.controllers == {0: "expert", 1: "expert", 2: "game"}
    part = demos.pedals_unsupervised(["game"])
    game = demos.episodes == 2
    assert game.any() and (~game).any()
    assert np.isnan(part.actions[game, 1:]).all()
    np.testing.assert_array_equal(part.actions[game, 0], demos.actions[game, 0])
    np.testing.assert_array_equal(part.actions[~game], demos.actions[~game])
    assert not np.isnan(demos.actions).any(), "the loaded demonstrations are left as they were"


def test_a_nan_target_is_left_out_of_the_cloning_loss(expert_dataset):
    cfg = load_config("td3", {**SMALL, "demonstrations.dataset": str(expert_dataset)})
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
    agent = build_agent(cfg, env, "cpu")
    predicted = torch.tensor([[0.1, 0.5, 0.0], [0.0, 0.5, 0.9]])
    target = torch.tensor([[0.0, np.nan, np.nan], [0.0, 0.5, 0.0]])
    # taught: 0.01 (steer of row 1), 0, 0, 0.81 (brake of row 2): their mean over 4
    assert agent._cloning_loss(predicted, target).item() == pytest.approx(0.82 / 4)
    agent.bc_control_weights = np.array([2.0, 0.5, 0.5], np.float32)
    # (2 * 0.01 + 2 * 0 + 0.5 * 0 + 0.5 * 0.81) / (2 + 2 + 0.5 + 0.5) * mean(w) = 1
    assert agent._cloning_loss(predicted, target).item() == pytest.approx(0.425 / 5)


def test_steer_only_from_reaches_the_cloning_memory_and_needs_cloning_alone(
        two_teacher_dataset):
    from pixeldrive.config import ConfigError
    from pixeldrive.demos import cloning_memory

    demo = {"dataset": str(two_teacher_dataset), "steer_only_from": ["game"],
            "pretrain_td": False, "seed_replay": False}
    cfg = load_config("td3", {**SMALL, "demonstrations": demo})
    env = make_env(cfg.env, cfg.discrete, cfg.num_max_steps)
    memory = cloning_memory(build_agent(cfg, env, "cpu"), cfg, env)
    actions = memory.sample(512).actions
    share = np.isnan(actions[:, 1]).mean()
    assert 0.15 < share < 0.6 and np.isfinite(actions[:, 0]).all()
    for bad in ({"pretrain_td": True}, {"seed_replay": True}):
        with pytest.raises(ConfigError, match="steer_only_from"):
            load_config("td3", {**SMALL, "demonstrations": {**demo, **bad}})
