"""Replay memory: rebuilt stacks against the stacks a frame-stacking env really produced."""

import io
from collections import deque
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pixeldrive.agents.replay import ReplayMemory


class Ref(NamedTuple):
    obs: np.ndarray
    action: np.ndarray
    reward: float
    next_obs: np.ndarray
    terminated: bool
    truncated: bool
    episode: int


class StackingEnv:
    """Random frames stacked as the project's env stacks them: reset repeats the first frame.

    ``pad="zeros"`` pads the reset stack with blank frames instead; ``palette`` small makes
    repeated frames (static screens) common; ``tagged`` writes the episode and step into the
    first two pixels of each frame.
    """

    def __init__(self, stack, frame_shape=(6, 5), seed=0, pad="repeat", palette=256, tagged=False):
        self.stack = stack
        self.frame_shape = frame_shape
        self.rng = np.random.default_rng(seed)
        self.pad = pad
        self.palette = palette
        self.tagged = tagged
        self.episode = -1
        self.t = 0

    def _frame(self):
        frame = self.rng.integers(0, self.palette, self.frame_shape, dtype=np.uint8)
        if self.tagged:
            frame[0, 0] = self.episode % 256
            frame[0, 1] = self.t % 256
        return frame

    def reset(self):
        self.episode += 1
        self.t = 0
        first = self._frame()
        if self.pad == "repeat":
            self.frames = deque([first] * self.stack, maxlen=self.stack)
        else:
            blank = np.zeros(self.frame_shape, dtype=np.uint8)
            self.frames = deque([blank] * (self.stack - 1) + [first], maxlen=self.stack)
        return np.stack(self.frames)

    def step(self):
        self.t += 1
        self.frames.append(self._frame())
        return np.stack(self.frames)


def run_episodes(env, episodes, seed=1):
    """Yield the transitions of ``episodes``, a list of (length, ending) where ending is
    "terminated", "truncated", or None for an episode still running at the end."""
    rng = np.random.default_rng(seed)
    for length, ending in episodes:
        obs = env.reset()
        for step in range(length):
            next_obs = env.step()
            last = step == length - 1
            yield Ref(
                obs=obs,
                action=rng.uniform(-1, 1, 3).astype(np.float32),
                reward=float(rng.normal()),
                next_obs=next_obs,
                terminated=last and ending == "terminated",
                truncated=last and ending == "truncated",
                episode=env.episode,
            )
            obs = next_obs


def add(memory, ref):
    memory.add(ref.obs, ref.action, ref.reward, ref.next_obs, ref.terminated, ref.truncated)


def random_episodes(rng, count, max_length, open_end=True):
    endings = ["terminated", "truncated"]
    episodes = [
        (int(rng.integers(1, max_length + 1)), endings[rng.integers(2)]) for _ in range(count)
    ]
    if open_end:
        episodes[-1] = (episodes[-1][0], None)
    return episodes


def assert_matches(batch, refs):
    """Every sampled transition equals the one the env produced (one-step memories)."""
    for row, index in enumerate(batch.indices):
        ref = refs[index]
        np.testing.assert_array_equal(batch.obs[row], ref.obs)
        np.testing.assert_array_equal(batch.next_obs[row], ref.next_obs)
        np.testing.assert_array_equal(batch.actions[row], ref.action)
        assert batch.rewards[row] == np.float32(ref.reward)
        assert batch.terminated[row] == float(ref.terminated)


def test_stacks_match_the_env_through_ring_wraparound():
    env = StackingEnv(stack=4)
    memory = ReplayMemory(50, (4, 6, 5), (3,), np.float32, seed=0)
    episodes = random_episodes(np.random.default_rng(2), count=80, max_length=15)
    refs = []
    for ref in run_episodes(env, episodes):
        add(memory, ref)
        refs.append(ref)
        if len(refs) % 7 == 0:
            batch = memory.sample(64)
            assert batch.obs.shape == (64, 4, 6, 5) and batch.obs.dtype == np.uint8
            assert np.all(batch.indices >= len(refs) - len(memory))
            assert np.all(batch.indices < len(refs))
            assert_matches(batch, refs)
    assert len(refs) > 4 * memory.capacity
    assert len(memory) <= memory.capacity


def test_no_stack_mixes_frames_of_two_episodes():
    env = StackingEnv(stack=4, tagged=True)
    memory = ReplayMemory(40, (4, 6, 5), (3,), np.float32, seed=3)
    episodes = random_episodes(np.random.default_rng(4), count=60, max_length=6)
    for ref in run_episodes(env, episodes):
        add(memory, ref)
    batch = memory.sample(500)
    for stacks in (batch.obs, batch.next_obs):
        episode_tags = stacks[:, :, 0, 0]
        assert np.all(episode_tags == episode_tags[:, -1:])
    np.testing.assert_array_equal(batch.obs[:, -1, 0, 0], batch.next_obs[:, -1, 0, 0])
    # Step tags inside a stack are the env's: consecutive, or repeats of the first frame.
    steps = batch.obs[:, :, 0, 1].astype(int)
    diffs = np.diff(steps, axis=1)
    assert np.all((diffs == 1) | ((diffs == 0) & (steps[:, 1:] == 0)))


def test_episodes_of_length_one():
    env = StackingEnv(stack=4)
    memory = ReplayMemory(20, (4, 6, 5), (3,), np.float32, seed=5)
    refs = list(run_episodes(env, [(1, "terminated"), (1, "truncated")] * 30))
    for ref in refs:
        add(memory, ref)
    batch = memory.sample(200)
    assert_matches(batch, refs)
    # Each obs is a reset stack: its first frame four times.
    assert np.all(batch.obs == batch.obs[:, :1])


def test_frame_ring_drops_the_oldest_transitions_once_their_frames_are_gone():
    env = StackingEnv(stack=4)
    memory = ReplayMemory(30, (4, 6, 5), (3,), np.float32, seed=6, frame_capacity=10)
    refs = list(run_episodes(env, [(1, "terminated")] * 40))
    for ref in refs:
        add(memory, ref)
    # Episodes of one step take two frames each (reset frame and next frame).
    assert len(memory) == 5
    batch = memory.sample(100)
    assert set(batch.indices.tolist()) == set(range(35, 40))
    assert_matches(batch, refs)


def test_len_reaches_capacity_when_episodes_are_long():
    env = StackingEnv(stack=4)
    memory = ReplayMemory(64, (4, 6, 5), (3,), np.float32, seed=7)
    for ref in run_episodes(env, [(100, "truncated")] * 5):
        add(memory, ref)
    assert len(memory) == 64


def test_zero_padded_reset_stacks_are_rebuilt_exactly():
    env = StackingEnv(stack=4, pad="zeros")
    memory = ReplayMemory(30, (4, 6, 5), (3,), np.float32, seed=8)
    episodes = random_episodes(np.random.default_rng(9), count=40, max_length=5)
    refs = list(run_episodes(env, episodes))
    for ref in refs:
        add(memory, ref)
    assert_matches(memory.sample(300), refs)


@settings(max_examples=40, deadline=None)
@given(
    lengths=st.lists(st.integers(1, 10), min_size=1, max_size=25),
    endings=st.lists(st.sampled_from(["terminated", "truncated"]), min_size=25, max_size=25),
    open_end=st.booleans(),
    capacity=st.integers(1, 30),
    stack=st.integers(1, 4),
    extra_frames=st.none() | st.integers(0, 20),
    palette=st.sampled_from([2, 256]),
    seed=st.integers(0, 2**16),
)
def test_property_rebuilt_stacks_equal_env_stacks(
    lengths, endings, open_end, capacity, stack, extra_frames, palette, seed
):
    episodes = list(zip(lengths, endings, strict=False))
    if open_end:
        episodes[-1] = (episodes[-1][0], None)
    env = StackingEnv(stack=stack, frame_shape=(3, 3), seed=seed, palette=palette)
    frame_capacity = None if extra_frames is None else stack + 1 + extra_frames
    memory = ReplayMemory(
        capacity, (stack, 3, 3), (3,), np.float32, seed=seed, frame_capacity=frame_capacity
    )
    refs = []
    for ref in run_episodes(env, episodes, seed=seed):
        add(memory, ref)
        refs.append(ref)
        assert 1 <= len(memory) <= capacity
        batch = memory.sample(4)
        assert_matches(batch, refs)
    # Sampling covers exactly the transitions the memory reports holding, the newest ones.
    batch = memory.sample(2000)
    assert set(batch.indices.tolist()) == set(range(len(refs) - len(memory), len(refs)))
    assert_matches(batch, refs)


def test_combined_mode_always_contains_the_last_transition():
    env = StackingEnv(stack=4)
    memory = ReplayMemory(25, (4, 6, 5), (3,), np.float32, mode="combined", seed=10)
    refs = []
    for ref in run_episodes(env, random_episodes(np.random.default_rng(11), 20, 8)):
        add(memory, ref)
        refs.append(ref)
        batch = memory.sample(8)
        assert len(batch.indices) == 8
        assert len(refs) - 1 in batch.indices
        assert_matches(batch, refs)
    # The rest is spread over the whole memory, not just the newest transitions.
    uniform = np.concatenate([memory.sample(8).indices[:-1] for _ in range(100)])
    assert uniform.min() == len(refs) - len(memory)


def test_online_mode_returns_exactly_the_last_transition():
    env = StackingEnv(stack=4)
    memory = ReplayMemory(10_000, (4, 6, 5), (3,), np.float32, mode="online")
    refs = []
    for ref in run_episodes(env, random_episodes(np.random.default_rng(12), 15, 6)):
        add(memory, ref)
        refs.append(ref)
        batch = memory.sample(32)
        assert batch.indices.tolist() == [len(refs) - 1]
        assert_matches(batch, refs)
    assert len(memory) == 1
    # No memory: the frames for one transition, not for the capacity asked for.
    assert memory.nbytes < 10 * 6 * 5 + 100


def expected_n_step(refs, index, n, gamma):
    """Walk forward from ``index`` by hand: the reward sum, discount and last summed index."""
    total, last = 0.0, index
    for k in range(n):
        j = index + k
        if j >= len(refs) or refs[j].episode != refs[index].episode:
            break
        total += gamma**k * refs[j].reward
        last = j
        if refs[j].terminated:
            return total, 0.0, last
    return total, gamma ** (last - index + 1), last


def test_n_step_returns_by_hand_with_vector_observations():
    gamma = 0.5
    memory = ReplayMemory(20, (2,), (), np.int64, n_step=3, gamma=gamma, seed=13)
    # Episode 0 terminates after 3 steps, episode 1 is truncated after 2, episode 2 runs on.
    episodes = [
        ([1.0, 2.0, 3.0], "terminated"),
        ([10.0, 20.0], "truncated"),
        ([5.0, 6, 7, 8], None),
    ]
    step = 0
    for rewards, ending in episodes:
        for t, reward in enumerate(rewards):
            last = t == len(rewards) - 1
            obs = np.array([step, 0.0], dtype=np.float32)
            next_obs = np.array([step, 1.0], dtype=np.float32)
            terminated = last and ending == "terminated"
            truncated = last and ending == "truncated"
            memory.add(obs, step, reward, next_obs, terminated, truncated)
            step += 1
    expected = {
        0: (1 + 0.5 * 2 + 0.25 * 3, 0.0, 1.0, 2),
        1: (2 + 0.5 * 3, 0.0, 1.0, 2),
        2: (3.0, 0.0, 1.0, 2),
        3: (10 + 0.5 * 20, 0.25, 0.0, 4),
        4: (20.0, 0.5, 0.0, 4),
        5: (5 + 0.5 * 6 + 0.25 * 7, 0.125, 0.0, 7),
        6: (6 + 0.5 * 7 + 0.25 * 8, 0.125, 0.0, 8),
        7: (7 + 0.5 * 8, 0.25, 0.0, 8),
        8: (8.0, 0.5, 0.0, 8),
    }
    batch = memory.sample(400)
    assert set(batch.indices.tolist()) == set(expected)
    for row, index in enumerate(batch.indices):
        reward, discount, terminated, last = expected[int(index)]
        assert batch.rewards[row] == pytest.approx(reward)
        assert batch.discounts[row] == pytest.approx(discount)
        assert batch.terminated[row] == terminated
        np.testing.assert_array_equal(batch.obs[row], [index, 0.0])
        np.testing.assert_array_equal(batch.next_obs[row], [last, 1.0])
        assert batch.actions[row] == index


def test_n_step_with_stacked_frames_through_wraparound():
    gamma, n = 0.9, 3
    env = StackingEnv(stack=4)
    memory = ReplayMemory(40, (4, 6, 5), (3,), np.float32, n_step=n, gamma=gamma, seed=14)
    refs = list(run_episodes(env, random_episodes(np.random.default_rng(15), 50, 7)))
    for ref in refs:
        add(memory, ref)
    batch = memory.sample(300)
    for row, index in enumerate(batch.indices):
        reward, discount, last = expected_n_step(refs, int(index), n, gamma)
        np.testing.assert_array_equal(batch.obs[row], refs[index].obs)
        np.testing.assert_array_equal(batch.next_obs[row], refs[last].next_obs)
        assert batch.rewards[row] == pytest.approx(reward, rel=1e-5, abs=1e-5)
        assert batch.discounts[row] == pytest.approx(discount, rel=1e-6)
        assert batch.terminated[row] == float(discount == 0.0)


def test_n_step_stops_at_the_newest_transition_of_an_episode_longer_than_capacity():
    gamma = 0.5
    memory = ReplayMemory(5, (1,), (), np.int64, n_step=3, gamma=gamma, seed=24)
    for t in range(12):
        memory.add(np.array([t]), t, float(t), np.array([t + 1]), False, False)
    batch = memory.sample(200)
    assert set(batch.indices.tolist()) == set(range(7, 12))
    by_index = {int(i): row for row, i in enumerate(batch.indices)}
    assert batch.rewards[by_index[11]] == pytest.approx(11.0)
    assert batch.discounts[by_index[11]] == pytest.approx(gamma)
    assert batch.next_obs[by_index[11]][0] == 12
    assert batch.rewards[by_index[10]] == pytest.approx(10 + gamma * 11)
    assert batch.discounts[by_index[10]] == pytest.approx(gamma**2)
    assert batch.rewards[by_index[7]] == pytest.approx(7 + gamma * 8 + gamma**2 * 9)
    assert batch.discounts[by_index[7]] == pytest.approx(gamma**3)
    assert batch.next_obs[by_index[7]][0] == 10


def test_one_step_discounts_follow_terminated():
    memory = ReplayMemory(10, (2,), (), np.int64, gamma=0.99, seed=16)
    for t in range(6):
        memory.add(np.zeros(2), 0, 1.0, np.zeros(2), terminated=t % 3 == 2, truncated=False)
    batch = memory.sample(100)
    np.testing.assert_allclose(batch.discounts, 0.99 * (1.0 - batch.terminated), rtol=1e-6)
    assert batch.terminated.dtype == np.float32 and batch.discounts.dtype == np.float32


@pytest.mark.parametrize("action_shape, action_dtype", [((3,), np.float32), ((), np.int64)])
def test_bytes_per_transition_for_stacked_128px_frames(action_shape, action_dtype):
    memory = ReplayMemory(100_000, (4, 128, 128), action_shape, action_dtype)
    assert memory.bytes_per_transition() <= 17 * 1024
    # The frame ring dominates: one 128x128 frame per transition plus the episode slack.
    assert memory.nbytes >= memory.frame_capacity * 128 * 128
    assert memory.frame_capacity >= memory.capacity


def test_vector_observations_are_stored_as_given():
    memory = ReplayMemory(15, (29,), (3,), np.float32, seed=17)
    rng = np.random.default_rng(18)
    refs = []
    for t in range(50):
        ref = Ref(
            obs=rng.normal(size=29).astype(np.float32),
            action=rng.uniform(-1, 1, 3).astype(np.float32),
            reward=float(rng.normal()),
            next_obs=rng.normal(size=29).astype(np.float32),
            terminated=t % 11 == 10,
            truncated=t % 7 == 6,
            episode=0,
        )
        add(memory, ref)
        refs.append(ref)
    assert len(memory) == 15
    batch = memory.sample(200)
    assert batch.obs.dtype == np.float32 and batch.obs.shape == (200, 29)
    assert set(batch.indices.tolist()) == set(range(35, 50))
    assert_matches(batch, refs)


def assert_same_batches(a, b):
    for field in a._fields:
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_state_dict_round_trip_through_npz_gives_identical_samples():
    env = StackingEnv(stack=4)
    refs = list(run_episodes(env, random_episodes(np.random.default_rng(19), 80, 9)))
    assert len(refs) > 300
    original = ReplayMemory(60, (4, 6, 5), (3,), np.float32, seed=20)
    for ref in refs[:200]:
        add(original, ref)
    original.sample(16)
    state = original.state_dict()
    assert all(isinstance(value, np.ndarray) for value in state.values())
    buffer = io.BytesIO()
    np.savez(buffer, **state)
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as saved:
        restored = ReplayMemory(60, (4, 6, 5), (3,), np.float32, seed=999)
        restored.load_state_dict(dict(saved))
    assert len(restored) == len(original)
    batch = restored.sample(500)
    assert_same_batches(original.sample(500), batch)
    assert_matches(batch, refs)
    for ref in refs[200:]:
        add(original, ref)
        add(restored, ref)
        assert_same_batches(original.sample(32), restored.sample(32))


def test_n_step_state_dict_round_trip_mid_episode():
    original = ReplayMemory(8, (2,), (3,), np.float32, n_step=3, gamma=0.9, seed=22)
    rng = np.random.default_rng(23)
    steps = [(rng.normal(size=2), rng.normal(size=3), rng.normal(), t % 5 == 4) for t in range(30)]
    for obs, action, reward, terminated in steps[:13]:
        original.add(obs, action, reward, obs + 1, terminated, False)
    restored = ReplayMemory(8, (2,), (3,), np.float32, n_step=3, gamma=0.9)
    restored.load_state_dict(original.state_dict())
    for obs, action, reward, terminated in steps[13:]:
        original.add(obs, action, reward, obs + 1, terminated, False)
        restored.add(obs, action, reward, obs + 1, terminated, False)
        assert_same_batches(original.sample(16), restored.sample(16))


def test_load_state_dict_refuses_another_capacity():
    memory = ReplayMemory(10, (2,), seed=0)
    memory.add(np.zeros(2), 0, 0.0, np.zeros(2), False, False)
    with pytest.raises(ValueError, match="capacity"):
        ReplayMemory(11, (2,)).load_state_dict(memory.state_dict())


def test_obs_that_does_not_continue_the_episode_is_refused():
    env = StackingEnv(stack=4)
    memory = ReplayMemory(10, (4, 6, 5), (3,), np.float32)
    first = env.reset()
    second = env.step()
    memory.add(first, np.zeros(3), 0.0, second, False, False)
    other_episode = env.reset()
    with pytest.raises(ValueError, match="does not continue"):
        memory.add(other_episode, np.zeros(3), 0.0, env.step(), False, False)
    # After a reset the memory was not told of, end_episode() starts a new episode.
    memory.end_episode()
    restart = env.reset()
    after = env.step()
    memory.add(restart, np.ones(3), 1.0, after, False, False)
    batch = memory.sample(50)
    newest = batch.indices == 1
    assert newest.any()
    np.testing.assert_array_equal(batch.obs[newest][0], restart)
    np.testing.assert_array_equal(batch.next_obs[newest][0], after)


def test_sampling_an_empty_memory_is_an_error():
    with pytest.raises(ValueError, match="empty"):
        ReplayMemory(10, (4, 6, 5)).sample(1)


def test_batch_to_torch_keeps_dtypes():
    env = StackingEnv(stack=4)
    memory = ReplayMemory(10, (4, 6, 5), (3,), np.float32, seed=21)
    for ref in run_episodes(env, [(5, "terminated")]):
        add(memory, ref)
    tensors = memory.sample(8).to_torch()
    import torch

    assert tensors["obs"].dtype == torch.uint8 and tuple(tensors["obs"].shape) == (8, 4, 6, 5)
    assert tensors["actions"].dtype == torch.float32
    assert tensors["rewards"].dtype == torch.float32
    assert tensors["terminated"].dtype == torch.float32
    assert tensors["indices"].dtype == torch.int64


def _filled(shift: int, seed: int = 0, **kwargs) -> ReplayMemory:
    rng = np.random.default_rng(5)
    m = ReplayMemory(200, (3, 24, 24), (3,), np.float32, seed=seed, random_shift=shift, **kwargs)
    o = rng.integers(0, 255, (3, 24, 24), dtype=np.uint8)
    for t in range(150):
        n = np.roll(o, -1, 0).copy()
        n[-1] = rng.integers(0, 255, (24, 24), dtype=np.uint8)
        m.add(o, rng.uniform(-1, 1, 3).astype(np.float32), 0.0, n, False, t % 40 == 39)
        o = n
    return m


def _offset(shifted: np.ndarray, plain: np.ndarray, p: int) -> tuple[int, int] | None:
    """The (dy, dx) that turns `plain` into `shifted` with edge padding, if any."""
    padded = np.pad(plain, ((0, 0), (p, p), (p, p)), mode="edge")
    h, w = plain.shape[1:]
    hits = [(dy - p, dx - p) for dy in range(2 * p + 1) for dx in range(2 * p + 1)
            if np.array_equal(padded[:, dy:dy + h, dx:dx + w], shifted)]
    return hits[0] if len(hits) == 1 else None


def test_random_shift_translates_whole_stacks_and_keeps_the_sampled_indices():
    p = 3
    plain, shifted = _filled(0), _filled(p)
    offsets = []
    for _ in range(5):
        a, b = plain.sample(16), shifted.sample(16)
        assert np.array_equal(a.indices, b.indices) and np.array_equal(a.rewards, b.rewards)
        for i in range(16):
            o, n = _offset(b.obs[i], a.obs[i], p), _offset(b.next_obs[i], a.next_obs[i], p)
            assert o is not None and n is not None  # one offset for all frames of a stack
            offsets += [o, n]
    assert all(max(abs(dy), abs(dx)) <= p for dy, dx in offsets)
    assert len(set(offsets)) > 20  # offsets vary from stack to stack, obs and next_obs alike
    assert any(o != n for o, n in zip(offsets[::2], offsets[1::2], strict=True))


def test_random_shift_needs_images():
    with pytest.raises(ValueError, match="random_shift"):
        ReplayMemory(10, (5,), (3,), np.float32, random_shift=2)
    with pytest.raises(ValueError, match="random_shift"):
        ReplayMemory(10, (3, 24, 24), (3,), np.float32, random_shift=-1)


def test_random_flip_mirrors_half_the_transitions_frames_and_action_together():
    flip_steer = np.array([-1.0, 1.0, 1.0], np.float32)
    plain = _filled(0)
    mirrored = _filled(0, mirror_action=lambda a: a * flip_steer)
    flipped = 0
    for _ in range(10):
        a, b = plain.sample(32), mirrored.sample(32)
        assert np.array_equal(a.indices, b.indices) and np.array_equal(a.rewards, b.rewards)
        for i in range(32):
            if np.array_equal(b.obs[i], a.obs[i]):
                assert np.array_equal(b.next_obs[i], a.next_obs[i])
                assert np.array_equal(b.actions[i], a.actions[i])
            else:  # the transition's mirror image: both stacks flipped, the steer reflected
                flipped += 1
                assert np.array_equal(b.obs[i], a.obs[i][..., ::-1])
                assert np.array_equal(b.next_obs[i], a.next_obs[i][..., ::-1])
                assert np.array_equal(b.actions[i], a.actions[i] * flip_steer)
    assert 100 < flipped < 220  # about half of 320
    # the memory itself is untouched: it samples what the plain one does without mirroring
    mirrored.mirror_action = None
    assert np.array_equal(mirrored._gather(a.indices).obs, plain._gather(a.indices).obs)
    assert np.array_equal(mirrored._gather(a.indices).actions, plain._gather(a.indices).actions)
    with pytest.raises(ValueError, match="not images"):
        ReplayMemory(10, (5,), (3,), np.float32, mirror_action=lambda a: a)


def test_a_discrete_grid_mirrors_each_index_to_the_reflected_steer_level():
    import gymnasium as gym

    from pixeldrive.envs.wrappers import Discretize1053, DiscretizeControls, mirror_action

    grid = Discretize1053(gym.make("pixeldrive/Race-v0", track_seed="oval"))
    mirrored = grid.mirrored_indices()
    assert np.array_equal(grid.table[mirrored], grid.table * np.array([-1, 1, 1], np.float32))
    assert np.array_equal(mirrored[mirrored], np.arange(1053))
    assert grid.table[mirrored[0]].tolist() == [1.0, 0.0, 0.0]  # full left → full right
    wrapped = gym.wrappers.TimeLimit(DiscretizeControls(grid.env, 5, 3, 1), 10)
    assert mirror_action(wrapped, discrete=True)(np.array([0, 1, 14])).tolist() == [12, 13, 2]
    with pytest.raises(TypeError, match="DiscretizeControls"):
        mirror_action(grid.env, discrete=True)
