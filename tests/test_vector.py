"""The batched vector env: the same episodes as separate envs, same-step autoreset, the SB3 view."""

import multiprocessing as mp
import threading
import time

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ClosedEnvironmentError

import handover_gym  # noqa: F401
from handover_gym.vector import POLL_S, BatchedVectorEnv, _next_message

ENV_ID = "handover_gym/ShadowHandover-v1"
NUM_ENVS, STEPS = 3, 260


def _actions(seed: int = 0) -> np.ndarray:
    """Mostly hold, now and then release: episodes end at different steps in different envs."""
    return (np.random.default_rng(seed).uniform(size=(STEPS, NUM_ENVS)) < 0.01).astype(np.int64)


def _separate_rollout(actions):
    envs = [gym.make(ENV_ID, disable_env_checker=True) for _ in range(NUM_ENVS)]
    obs = [env.reset(seed=i)[0] for i, env in enumerate(envs)]
    trajectory, finals = [np.stack(obs)], []
    for k, row in enumerate(actions):
        obs = []
        for i, env in enumerate(envs):
            o, _, terminated, truncated, info = env.step(int(row[i]))
            if terminated or truncated:
                finals.append((k, i, o, info["outcome"]["status"]))
                o, _ = env.reset()
            obs.append(o)
        trajectory.append(np.stack(obs))
    return np.stack(trajectory), finals


@pytest.fixture(scope="module")
def separate():
    return _separate_rollout(_actions())


@pytest.mark.parametrize("poll_s, in_process_block", [(POLL_S, True), (0.0, True), (POLL_S, False)])
def test_batched_env_steps_the_same_episodes_as_separate_envs(separate, poll_s, in_process_block):
    trajectory, finals = separate
    assert len(finals) >= NUM_ENVS  # the rollout does cross episode ends (autoreset is exercised)
    vec = BatchedVectorEnv.make(ENV_ID, NUM_ENVS, num_workers=2, poll_s=poll_s, in_process_block=in_process_block)
    try:
        obs, _ = vec.reset(seed=0)
        batched, batched_finals = [obs], []
        for k, row in enumerate(_actions()):
            obs, _, terminated, truncated, infos = vec.step(row)
            for i in np.flatnonzero(terminated | truncated):
                assert infos["_final_obs"][i]
                batched_finals.append((k, int(i), infos["final_obs"][i], infos["final_info"]["outcome"]["status"][i]))
            batched.append(obs)
    finally:
        vec.close()
    np.testing.assert_array_equal(np.stack(batched), trajectory)  # bit for bit, resets included
    assert [(k, i, s) for k, i, _, s in batched_finals] == [(k, i, s) for k, i, _, s in finals]
    for (_, _, o_batched, _), (_, _, o_single, _) in zip(batched_finals, finals):
        np.testing.assert_array_equal(o_batched, o_single)


def test_sb3_view_reports_terminal_observations(separate):
    pytest.importorskip("stable_baselines3")
    from train.vec_env import BatchedSB3VecEnv

    trajectory, finals = separate
    vec = BatchedSB3VecEnv(ENV_ID, NUM_ENVS, num_workers=1)
    try:
        vec.seed(0)
        np.testing.assert_array_equal(vec.reset(), trajectory[0])
        k_end, i_end, o_end, status = finals[0]
        for k, row in enumerate(_actions()[: k_end + 1]):
            obs, _, dones, infos = vec.step(row)
        assert dones[i_end] and infos[i_end]["outcome"]["status"] == status
        np.testing.assert_array_equal(infos[i_end]["terminal_observation"], o_end)
        np.testing.assert_array_equal(obs, trajectory[k_end + 1])
    finally:
        vec.close()


def test_a_failing_block_raises_in_the_main_process():
    vec = BatchedVectorEnv.make(ENV_ID, 2, num_workers=2)  # env 0 in this process, env 1 in a worker
    try:
        vec.reset(seed=0)
        with pytest.raises(RuntimeError, match="block 1 failed(.|\n)*unknown key"):
            vec.reset_each([0, 1], [None, {"no such option": 1}])  # an option the env rejects, in the worker's env
        vec.step(np.array([0, 0]))  # every block answered: the env is still usable
        with pytest.raises(ValueError, match="unknown key"):
            vec.reset_each([0, 1], [{"no such option": 1}, None])  # in this process's env: its own exception
        assert vec.get_attr("render_mode") == (None, None)  # the worker's answer to that reset was read
    finally:
        vec.close()


def test_actions_the_single_env_refuses_are_refused_before_any_env_steps():
    """A float is refused, not truncated (0.7 -> 0), and so is an integer out of {0, 1}, in this
    process, naming the allowed values; no env has stepped (the observations are unchanged)."""
    vec = BatchedVectorEnv.make(ENV_ID, 2, num_workers=2)
    try:
        obs, _ = vec.reset(seed=0)
        for actions in ([0.7, 0], [1.0, 0], [0, 7], [-1, 0]):
            with pytest.raises(ValueError, match=r"actions must be integers in \{0, 1\} \(0 hold, 1 release\)"):
                vec.step(np.array(actions))
            np.testing.assert_array_equal(vec.observations, obs)
        vec.step(np.array([True, False]))  # booleans are integers to the single env too
    finally:
        vec.close()


def _worker_processes(before: set) -> list:
    return sorted(set(mp.active_children()) - before, key=lambda p: p.pid)


@pytest.mark.parametrize("when", ["idle", "while stepping"])
def test_a_worker_that_dies_is_a_runtime_error_naming_its_block_and_the_env_closes(when):
    """SIGKILL to block 1's worker, between steps or at a random moment of a stepping loop: the
    next call (or the one under way) raises the RuntimeError naming block 1, the other worker ends,
    and the env refuses further calls."""
    before = set(mp.active_children())
    vec = BatchedVectorEnv.make(ENV_ID, 3, num_workers=3)  # env 0 here, env 1 and env 2 in workers
    workers = _worker_processes(before)
    assert len(workers) == 2
    vec.reset(seed=0)
    if when == "idle":
        workers[0].kill()
        workers[0].join()
    else:
        threading.Timer(0.3, workers[0].kill).start()
    with pytest.raises(RuntimeError, match=r"worker process of block 1 died \(exit code -9\)"):
        for _ in range(100_000):  # ~2 minutes of steps at most; the kill comes within 0.3 s
            vec.step(np.zeros(3, dtype=np.int64))
    assert vec.closed and not any(p.is_alive() for p in workers)
    with pytest.raises(ClosedEnvironmentError):
        vec.step(np.zeros(3, dtype=np.int64))
    vec.close()  # closing again is harmless


@pytest.mark.parametrize("num_workers", [1, 2])
def test_every_call_after_close_is_refused(num_workers):
    vec = BatchedVectorEnv.make(ENV_ID, 2, num_workers=num_workers)
    vec.reset(seed=0)
    vec.close()
    for call in (lambda: vec.step(np.zeros(2, dtype=np.int64)), lambda: vec.reset(seed=0),
                 lambda: vec.get_attr("render_mode"), lambda: vec.set_attr("render_mode", None)):
        with pytest.raises(ClosedEnvironmentError, match="after close"):
            call()
    vec.close()


def _env_that_cannot_be_built():
    raise RuntimeError("this env cannot be built")


def test_an_env_that_cannot_be_built_fails_the_constructor_and_ends_every_worker():
    from handover_gym.vector import make_env_fn

    fns = [make_env_fn(ENV_ID)] * 2 + [_env_that_cannot_be_built]  # blocks: this process, worker 1, worker 2
    children_before = set(mp.active_children())
    with pytest.raises(RuntimeError, match="block 2 failed(.|\n)*this env cannot be built"):
        BatchedVectorEnv(fns, num_workers=3)
    assert set(mp.active_children()) <= children_before  # worker 1, which had built its env, was closed too


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="num_workers"):
        BatchedVectorEnv.make(ENV_ID, 2, num_workers=3)
    with pytest.raises(ValueError, match="in_process_block"):
        BatchedVectorEnv.make(ENV_ID, 2, num_workers=1, in_process_block=1)
    for poll_s in (-0.001, 2.0, "1ms", True):
        with pytest.raises(ValueError, match="poll_s"):
            BatchedVectorEnv.make(ENV_ID, 2, num_workers=1, poll_s=poll_s)
    with pytest.raises(ValueError, match="window must be an integer in"):  # an env kwarg, checked by the env
        BatchedVectorEnv.make(ENV_ID, 2, num_workers=2, observation="forces", window=10**6)


class _WatchedEnd:
    """A pipe end that notes when ``poll`` (and with what timeout) and ``recv`` are called."""

    def __init__(self, end):
        self.end, self.polls, self.recv_at = end, [], None

    def poll(self, timeout=0.0):
        self.polls.append((time.perf_counter(), timeout))
        return self.end.poll(timeout)

    def recv(self):
        self.recv_at = time.perf_counter()
        return self.end.recv()


def test_a_worker_polls_for_its_next_message_then_blocks_for_it():
    """A message already waiting is taken at once; with none, the worker polls (non-blocking
    polls, for ``poll_s``) and then blocks in ``recv`` until the message comes, long before it
    does.  Timed by when the calls are made, not by CPU time, which a loaded machine's scheduler
    decides (a CPU-time bound failed there: 1.8 ms of polling in 50 ms of wall time)."""
    main_end, worker_end = mp.Pipe()
    main_end.send(("step", None))
    waiting = _WatchedEnd(worker_end)
    assert _next_message(waiting, 0.05) == ("step", None)
    assert len(waiting.polls) == 1

    poll_s, late_s = 0.05, 1.0
    watched = _WatchedEnd(worker_end)
    threading.Timer(late_s, main_end.send, args=(("reset", 3),)).start()
    started = time.perf_counter()
    assert _next_message(watched, poll_s) == ("reset", 3)
    assert time.perf_counter() - started >= late_s * 0.9  # it waited for the message
    assert all(timeout == 0 for _, timeout in watched.polls) and len(watched.polls) > 1
    assert watched.polls[-1][0] - started >= poll_s * 0.9  # it polled for poll_s
    assert watched.recv_at - started < late_s * 0.9  # then it blocked in recv, well before the message came
