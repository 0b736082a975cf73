"""Known answers for every learning target and loss, worked out by hand.

The agents' networks are swapped for tiny ones with set weights (a Q table indexed by the
observation, linear actor and critic heads), so every number an update computes can be
written down in a comment. Online and target networks always disagree, so using one where
the other belongs changes the answer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from pixeldrive.models.heads import ActorHead, CriticHead, DuelingQHead
from pixeldrive.models.networks import Actor, ActorCritic, Critic, TwinCritic
from torch import nn

from pixeldrive.agents import DDPGAgent, DQNAgent, TD3Agent
from pixeldrive.agents.replay import Batch, ReplayMemory
from pixeldrive.config import TrainConfig, validate_config

LN2, LN3 = math.log(2.0), math.log(3.0)


def config(algorithm: str, **sections) -> TrainConfig:
    data = {"algorithm": algorithm, "env": {"obs_type": "state"}, "discount_factor": 0.5,
            "loss": "mse", "clip_grad_norm": None, "target_update_interval": 1000,
            "network": {"features": 8, "hidden": 8, "state_hidden": [8, 8]}}
    if algorithm in ("dqn", "ddqn", "d3qn"):
        data["network"]["dueling"] = algorithm == "d3qn"
        data["optimizer"] = {"optimizer": "sgd", "learning_rate": 0.1}
    else:
        data["critic"] = {"hidden": 8, "state_hidden": [8, 8]}
        data["strategy"] = {"method": "gaussian", "sigma": [0.1, 0.1, 0.1]}
        data["actor_optimizer"] = data["critic_optimizer"] = {"optimizer": "sgd",
                                                              "learning_rate": 0.1}
    data.update(sections)
    return validate_config(data, f"<{algorithm} known-answer config>")


def one_batch(obs, actions, rewards, next_obs, discounts) -> Batch:
    f32 = lambda x: np.asarray(x, np.float32)  # noqa: E731
    n = len(rewards)
    return Batch(obs=f32(obs), actions=np.asarray(actions), rewards=f32(rewards),
                 next_obs=f32(next_obs), terminated=f32(np.asarray(discounts) == 0),
                 discounts=f32(discounts), indices=np.arange(n))


# -- the DQN family ----------------------------------------------------------------------------

class QTable(nn.Module):
    """Q values looked up by the observation, a (B, 1) float state id."""

    def __init__(self, table) -> None:
        super().__init__()
        self.table = nn.Parameter(torch.tensor(table, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.table[obs[:, 0].long()]


# state 0: where the batch acts; state 1: the next state, where online and target disagree
ONLINE = [[0.0, 2.0, 0.0], [1.0, 5.0, 2.0]]
TARGET = [[0.0, 0.0, 0.0], [4.0, 0.0, 3.0]]


def dqn_with_tables(algorithm: str, loss: str = "mse") -> DQNAgent:
    agent = DQNAgent(config(algorithm, loss=loss), (1,), 3, "cpu", np.random.default_rng(0))
    agent.online, agent.target = QTable(ONLINE), QTable(TARGET)
    agent.target.requires_grad_(False)
    agent.optimizer = torch.optim.SGD(agent.online.parameters(), lr=0.0)
    return agent


def dqn_loss(agent: DQNAgent, action: int, reward: float, discount: float) -> float:
    return agent.update(one_batch([[0]], [action], [reward], [[1]], [discount]))["loss"]


def test_dqn_target_is_the_target_networks_max() -> None:
    agent = dqn_with_tables("dqn")
    # y = r + γ·max_a Q_target(s', a) = 1 + 0.5·max(4, 0, 3) = 3; q = Q(s, 0) = 0
    assert dqn_loss(agent, 0, 1.0, 0.5) == pytest.approx((0.0 - 3.0) ** 2)  # 9
    # q = Q(s, 1) = 2: (2 − 3)² = 1
    assert dqn_loss(agent, 1, 1.0, 0.5) == pytest.approx(1.0)
    # a terminal transition (discount 0): y = r = 1; (0 − 1)² = 1
    assert dqn_loss(agent, 0, 1.0, 0.0) == pytest.approx(1.0)


def test_double_dqn_picks_with_the_online_network_and_scores_with_the_target() -> None:
    agent = dqn_with_tables("ddqn")
    # a* = argmax Q_online(s') = argmax(1, 5, 2) = 1; y = 1 + 0.5·Q_target(s', 1) = 1 + 0 = 1
    assert dqn_loss(agent, 0, 1.0, 0.5) == pytest.approx((0.0 - 1.0) ** 2)  # 1
    # reward 3, discount 0.25: y = 3 + 0.25·0 = 3; q = 2: (2 − 3)² = 1 — while plain DQN's
    # y = 3 + 0.25·4 = 4 would give 4
    assert dqn_loss(agent, 1, 3.0, 0.25) == pytest.approx(1.0)


def test_huber_loss_is_quadratic_near_the_target_and_linear_far_from_it() -> None:
    agent = dqn_with_tables("dqn", loss="huber")
    # DQN y = 3: q = 2 is 1 away → ½·1² = 0.5; q = 0 is 3 away → 3 − ½ = 2.5
    assert dqn_loss(agent, 1, 1.0, 0.5) == pytest.approx(0.5)
    assert dqn_loss(agent, 0, 1.0, 0.5) == pytest.approx(2.5)


def test_the_update_moves_q_to_the_target_by_the_mse_gradient() -> None:
    agent = dqn_with_tables("ddqn")
    agent.optimizer = torch.optim.SGD(agent.online.parameters(), lr=0.5)
    # a batch of one: dL/dq = 2(q − y) = 2(0 − 1) = −2; q ← 0 − 0.5·(−2) = 1 = y
    dqn_loss(agent, 0, 1.0, 0.5)
    assert agent.online.table[0].tolist() == pytest.approx([1.0, 2.0, 0.0])
    assert agent.target.table[1].tolist() == TARGET[1], "the target is not trained"


def test_dueling_head_is_value_plus_advantage_minus_mean_advantage() -> None:
    head = DuelingQHead(2, n_actions=3, hidden=None)
    with torch.no_grad():
        value, advantage = head.value[0], head.advantage[0]
        value.weight.copy_(torch.tensor([[1.0, 1.0]]))
        value.bias.fill_(0.5)
        advantage.weight.copy_(torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]))
        advantage.bias.copy_(torch.tensor([0.0, 0.0, -3.0]))
        q = head(torch.tensor([[1.0, 2.0]]))
    # V = 1 + 2 + 0.5 = 3.5; A = (1, 2, 1 + 2 − 3) = (1, 2, 0), mean 1;
    # Q = 3.5 + (1, 2, 0) − 1 = (3.5, 4.5, 2.5)
    assert q.tolist() == [pytest.approx([3.5, 4.5, 2.5])]


# -- n-step returns ------------------------------------------------------------------------------

def test_n_step_returns_stop_at_terminals_truncations_and_the_newest_step() -> None:
    memory = ReplayMemory(100, (1,), (), np.int64, n_step=3, gamma=0.5, seed=0)
    steps = [  # (reward, terminated, truncated)
        (1, False, False), (2, False, False), (4, True, False),  # episode 0 ends terminated
        (8, False, False), (16, False, False), (32, False, True),  # episode 1 is truncated
        (1, False, False), (1, False, False), (1, False, False), (1, False, False),  # open
    ]
    for t, (reward, terminated, truncated) in enumerate(steps):
        memory.add([t], 0, reward, [t + 0.5], terminated, truncated)
    # index: (reward sum, discount γ^steps or 0 at a terminal, next_obs of the last summed)
    expected = {
        0: (1 + 0.5 * 2 + 0.25 * 4, 0.0, 2.5),  # 3: the terminal is inside the window
        1: (2 + 0.5 * 4, 0.0, 2.5),  # 4
        2: (4, 0.0, 2.5),
        3: (8 + 0.5 * 16 + 0.25 * 32, 0.125, 5.5),  # 24: truncation bootstraps, γ³
        4: (16 + 0.5 * 32, 0.25, 5.5),  # 32: cut at the truncation, two steps, γ²
        5: (32, 0.5, 5.5),
        6: (1 + 0.5 + 0.25, 0.125, 8.5),  # 1.75: a full window
        7: (1 + 0.5 + 0.25, 0.125, 9.5),
        8: (1 + 0.5, 0.25, 9.5),  # the newest step ends the window
        9: (1, 0.5, 9.5),
    }
    batch = memory.sample(400)
    assert set(batch.indices.tolist()) == set(expected)
    for i, index in enumerate(batch.indices.tolist()):
        reward, discount, next_obs = expected[index]
        assert batch.rewards[i] == pytest.approx(reward), index
        assert batch.discounts[i] == pytest.approx(discount), index
        assert batch.terminated[i] == (discount == 0.0), index
        assert batch.next_obs[i, 0] == next_obs, index
        assert batch.obs[i, 0] == index, index


# -- DDPG and TD3 --------------------------------------------------------------------------------

class Features(nn.Module):
    """The observation itself as the feature vector: (B, 1) → (B, 1)."""

    features = 1

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return obs.float()


def actor(steer_weight: float) -> Actor:
    """steer = tanh(steer_weight·f), accel = σ(ln 3) = 0.75, brake = σ(−ln 3) = 0.25."""
    head = ActorHead(1, hidden=None)
    with torch.no_grad():
        head.out.weight.copy_(torch.tensor([[steer_weight], [0.0], [0.0]]))
        head.out.bias.copy_(torch.tensor([0.0, LN3, -LN3]))
    return Actor(Features(), head)


def critic(weights, bias: float) -> Critic:
    """Q(f, a) = weights · (f, steer, accel, brake) + bias."""
    head = CriticHead(1, hidden=None)
    with torch.no_grad():
        head.out.weight.copy_(torch.tensor([weights], dtype=torch.float32))
        head.out.bias.fill_(bias)
    return Critic(Features(), head)


def continuous_agent(cls, online: ActorCritic, target: ActorCritic, **sections):
    agent = cls(config("td3" if cls is TD3Agent else "ddpg", **sections), (1,), "cpu",
                np.random.default_rng(0))
    agent.ac, agent.target = online, target
    target.requires_grad_(False)
    agent.actor_optimizer = torch.optim.SGD(online.actor_parameters(), lr=0.0)
    agent.critic_optimizer = torch.optim.SGD(online.critic_parameters(), lr=0.0)
    return agent


# The target actor at f' = 0.5: steer tanh(2 ln 2 · 0.5) = tanh(ln 2) = 0.6, accel 0.75,
# brake 0.25. The online actor steers the other way (−0.6) there: a target computed with it
# differs.
TARGET_ACTOR, ONLINE_ACTOR = 2 * LN2, -2 * LN2
# Q'(f', a') = 0.5 + 2·0.6 + 0.75 − 0.25 + 0.5 = 2.7 (and with the online actor's −0.6: 0.3)
Q1_TARGET = ([1.0, 2.0, 1.0, -1.0], 0.5)
# Q2'(f', a') = 0.6 + 0.75 + 0.25 + 0.3 = 1.9
Q2_TARGET = ([0.0, 1.0, 1.0, 1.0], 0.3)
ZERO = ([0.0, 0.0, 0.0, 0.0], 0.0)  # an online critic that says 0 everywhere


def target_batch(size: int = 1) -> Batch:
    return one_batch([[-0.5]] * size, [[0.2, 0.3, 0.4]] * size, [1.0] * size,
                     [[0.5]] * size, [0.5] * size)


def test_ddpg_target_uses_the_target_actor_and_critic_on_the_next_state() -> None:
    online = ActorCritic(actor(ONLINE_ACTOR), critic(*ZERO))
    target = ActorCritic(actor(TARGET_ACTOR), critic(*Q1_TARGET))
    agent = continuous_agent(DDPGAgent, online, target)
    metrics = agent.update(target_batch())
    # y = r + γ·Q'(s', μ'(s')) = 1 + 0.5·2.7 = 2.35; q = 0: loss (0 − 2.35)² = 5.5225
    assert metrics["critic_loss"] == pytest.approx(2.35 ** 2)


def twin(q1, q2) -> TwinCritic:
    return TwinCritic(critic(*q1), critic(*q2))


def test_td3_target_is_the_smaller_twin() -> None:
    online = ActorCritic(actor(ONLINE_ACTOR), twin(ZERO, ZERO))
    target = ActorCritic(actor(TARGET_ACTOR), twin(Q1_TARGET, Q2_TARGET))
    agent = continuous_agent(TD3Agent, online, target, td3={"policy_noise": 0.0})
    metrics = agent.update(target_batch())
    # y = 1 + 0.5·min(2.7, 1.9) = 1.95; both critics' losses: 2·(0 − 1.95)² = 7.605
    assert metrics["critic_loss"] == pytest.approx(2 * 1.95 ** 2)
    # the twins swapped: the minimum is the same
    target = ActorCritic(actor(TARGET_ACTOR), twin(Q2_TARGET, Q1_TARGET))
    agent = continuous_agent(TD3Agent, online, target, td3={"policy_noise": 0.0})
    assert agent.update(target_batch())["critic_loss"] == pytest.approx(2 * 1.95 ** 2)


def test_td3_target_policy_noise_is_clipped() -> None:
    online = ActorCritic(actor(ONLINE_ACTOR), twin(ZERO, ZERO))
    # Q1' = steer, Q2' = 1.2 − steer: with steer 0.6 ± 0.1 the smaller is 0.5 either way
    # (0.5 vs 0.7, or 0.5 vs 0.7 the other way round)
    target = ActorCritic(actor(TARGET_ACTOR),
                         twin(([0.0, 1.0, 0.0, 0.0], 0.0), ([0.0, -1.0, 0.0, 0.0], 1.2)))
    agent = continuous_agent(TD3Agent, online, target,
                             td3={"policy_noise": 100.0, "noise_clip": 0.1})
    torch.manual_seed(0)
    # noise of scale 100 clipped to ±0.1: y = 1 + 0.5·0.5 = 1.25 for every sample;
    # loss 2·(0 − 1.25)² = 3.125. Unclipped, steer would hit ±1: min(1, 0.2) or min(−1, 2.2).
    assert agent.update(target_batch(32))["critic_loss"] == pytest.approx(2 * 1.25 ** 2)


def actor_batch() -> Batch:
    # f = 0.5 and −0.5: the online actor steers −0.6 and +0.6 (accel 0.75, brake 0.25)
    return one_batch([[0.5], [-0.5]], [[0.0, 0.5, 0.5]] * 2, [0.0, 0.0], [[0.0]] * 2,
                     [0.5, 0.5])


# the online critic for the actor's loss: Q1 = steer + 0.2 → −0.4 and 0.8 on actor_batch;
# Q2 = 10·steer, which the actor loss must not use
Q1_ACTOR, Q2_ACTOR = ([0.0, 1.0, 0.0, 0.0], 0.2), ([0.0, 10.0, 0.0, 0.0], 0.0)


def test_ddpg_actor_loss_is_minus_the_mean_q_of_its_actions() -> None:
    online = ActorCritic(actor(ONLINE_ACTOR), critic(*Q1_ACTOR))
    agent = continuous_agent(DDPGAgent, online, ActorCritic(actor(TARGET_ACTOR),
                                                            critic(*ZERO)))
    # −mean(−0.4, 0.8) = −0.2
    assert agent.update(actor_batch())["actor_loss"] == pytest.approx(-0.2)


def test_td3_actor_steps_every_policy_delay_on_the_first_critic() -> None:
    online = ActorCritic(actor(ONLINE_ACTOR), twin(Q1_ACTOR, Q2_ACTOR))
    target = ActorCritic(actor(TARGET_ACTOR), twin(ZERO, ZERO))
    agent = continuous_agent(TD3Agent, online, target, td3={"policy_delay": 3})
    losses = [agent.update(actor_batch()).get("actor_loss") for _ in range(6)]
    # critic updates 3 and 6 step the actor: −mean Q1 = −0.2 (Q2 would give −mean(−6, 6) = 0)
    assert losses == [None, None, pytest.approx(-0.2), None, None, pytest.approx(-0.2)]


def test_td3_bc_actor_loss_adds_the_weighted_cloning_term() -> None:
    online = ActorCritic(actor(ONLINE_ACTOR), twin(Q1_ACTOR, Q2_ACTOR))
    target = ActorCritic(actor(TARGET_ACTOR), twin(ZERO, ZERO))
    agent = continuous_agent(TD3Agent, online, target, td3={"policy_delay": 1})
    # the demonstration: at f = 0.5 the expert steered 0 with full throttle and brake 0.25,
    # where the actor says (−0.6, 0.75, 0.25)
    agent.bc_batches = lambda: one_batch([[0.5]], [[0.0, 1.0, 0.25]], [0.0], [[0.0]], [0.5])
    agent.bc_weight = 2.0
    # −mean(q)/mean|q| = −0.2/0.6 = −1/3; bc = ((−0.6)² + 0.25² + 0²)/3 = 0.4225/3;
    # loss = −1/3 + 2·0.4225/3 = −0.155/3
    assert agent.update(actor_batch())["actor_loss"] == pytest.approx(-0.155 / 3)
