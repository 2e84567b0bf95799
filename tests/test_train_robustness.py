"""Training as a careless or hostile user meets it: a killed validation worker, a kill
inside a checkpoint's write, two runs into one directory, a torn log line, a model or classifier
file that does not fit, options that would be ignored, and every bad config: each ends in a
finished run or a one-line error (exit 2 from the CLI, a ValueError naming the key or the file)."""

import json
import shutil
import signal
import subprocess
import sys
import threading
import time
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import psutil
import pytest
import yaml

from eval.cli import main
from handover_gym.run_files import LOCK_FILE, LOCK_HOLDER_FILE, PARTIAL_SUFFIX
from train import ENV_ID
from train.agent_policy import load_model, make_agent, shipped_path
from train.checkpoints import CHECKPOINTS, latest_checkpoint
from train.config import CONFIG_DIR, CONFIG_FILES, load_config
from train.runlog import append_entry, read_log
from train.selection import ValidationPool
from train.training_run import LOGS, train_one_run

TINY_DQN = {"n_envs": 1, "learning_starts": 50, "buffer_size": 2000, "train_freq": 4, "target_update_interval": 100}
TINY_SETTINGS = {"eval_freq": 1000, "eval_episodes": 1, "checkpoint_freq": 100, "n_workers": 1, "eval_workers": 1}
HANG_BOUND_S = 240  # far above an evaluation of 40 episodes on a busy machine; a hang never ends
# into an evaluation of POOL_EPISODES (10 tasks of 4 on 2 workers: ~10 s on a quiet machine, the shipped
# v2 DQN ending many episodes at their pull): inside an episode.  With 8 episodes a quiet machine
# finished the evaluation within this delay and no worker was killed.
KILL_DELAY_S = 1.5
POOL_EPISODES = 40


def tiny_dqn_config(path: Path, **entry) -> Path:
    data = yaml.safe_load((CONFIG_DIR / CONFIG_FILES["dqn"]).read_text())
    data[ENV_ID].update(TINY_DQN | entry)
    data["handover_train"].update(TINY_SETTINGS)
    path.write_text(yaml.safe_dump(data))
    return path


def one_line_error(capsys, argv: list[str]) -> str:
    """``handover ARGV``'s error line, checked to be exit 2 with one line and no traceback."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


# --- item 2: a killed validation worker ------------------------------------------------------------

def _pool_workers() -> list[psutil.Process]:
    return [p for p in psutil.Process().children() if any("spawn_main" in part for part in p.cmdline())]


def _kill_workers(stop: threading.Event, ready, keep_killing: bool, killed: list) -> None:
    """Once ``ready()`` and ``KILL_DELAY_S`` later, SIGKILL a pool worker (once), or every pool
    worker every time (``keep_killing``: killing one of two left the task's worker alive when it
    was the idle one, and on a quiet machine the evaluation then finished)."""
    while not stop.is_set():
        workers = _pool_workers()
        if workers and ready():
            time.sleep(KILL_DELAY_S)
            for worker in workers if keep_killing else workers[:1]:
                try:
                    worker.send_signal(signal.SIGKILL)
                except psutil.NoSuchProcess:
                    continue
                killed.append(worker.pid)
            if killed and not keep_killing:
                return
        time.sleep(0.05)


def _run_with_a_killer(job, ready=lambda: True, keep_killing: bool = False) -> dict:
    """``job()`` in a thread while another kills pool workers; its result or error."""
    stop, outcome, killed = threading.Event(), {}, []
    killer = threading.Thread(target=_kill_workers, args=(stop, ready, keep_killing, killed), daemon=True)

    def play():
        try:
            outcome["result"] = job()
        except Exception as err:  # noqa: BLE001 -- handed to the test
            outcome["error"] = err

    player = threading.Thread(target=play, daemon=True)
    killer.start()
    player.start()
    player.join(HANG_BOUND_S)
    stop.set()
    assert not player.is_alive(), "the run hangs after a worker was killed"
    assert killed, "no worker was killed: the test tested nothing"
    return outcome


def test_a_validation_worker_killed_inside_an_episode_is_replaced_and_the_evaluation_played_again():
    """The pool plays POOL_EPISODES episodes (tasks of 4) twice: the first time to warm it up
    (workers started, model loaded), the second with a worker killed ``KILL_DELAY_S`` into it,
    inside an episode (the pool's statuses are this process's: tests/test_train.py)."""
    model = load_model("dqn", shipped_path("dqn"))
    with ValidationPool("dqn", POOL_EPISODES, {"observation": "features"}, 2) as pool:
        expected = pool.outcomes(model)
        with pytest.warns(UserWarning, match="died"):
            outcome = _run_with_a_killer(lambda: pool.outcomes(model))
    assert outcome == {"result": expected}


def test_a_validation_pool_whose_workers_keep_dying_stops_with_a_one_line_error():
    model = load_model("dqn", shipped_path("dqn"))
    with ValidationPool("dqn", 4, {"observation": "features"}, 2) as pool:
        outcome = _run_with_a_killer(lambda: pool.outcomes(model), keep_killing=True)
    assert isinstance(outcome.get("error"), ChildProcessError), outcome  # an OSError: the CLI's exit 2
    assert "worker process died" in str(outcome["error"])


def test_training_whose_validation_worker_is_killed_plays_every_evaluation(tmp_path):
    """``eval_workers: 2`` (the env stepped in this process: the pool's are the only workers); a
    worker killed inside the second evaluation (``KILL_DELAY_S`` after the first is on file; 100
    training steps take less than that, the evaluation far more)."""
    config = tiny_dqn_config(tmp_path / "dqn.yml")
    data = yaml.safe_load(config.read_text())
    data["handover_train"].update(eval_workers=2, eval_episodes=POOL_EPISODES, eval_freq=100)
    config.write_text(yaml.safe_dump(data))
    log = tmp_path / "run" / "evaluations.jsonl"
    with pytest.warns(UserWarning, match="died"):
        outcome = _run_with_a_killer(lambda: train_one_run("dqn", 0, 200, tmp_path / "run", config), ready=log.exists)
    assert outcome["result"]["steps"] == 200, outcome
    assert [e["timesteps"] for e in read_log(log)] == [100, 200]


# --- item 4: a kill inside a checkpoint's write ----------------------------------------------------

KILL_INSIDE_WRITE = """
import io, os, signal, sys
from pathlib import Path
import train.checkpoints as checkpoints
from handover_gym.run_files import partial_path
from train.training_run import train_one_run

calls = []
def write_half_then_die(path, write):
    calls.append(path.name)
    if len(calls) == int(sys.argv[1]):
        data = io.BytesIO()
        write(data)
        partial = partial_path(path)
        partial.write_bytes(data.getvalue()[: len(data.getvalue()) // 2])
        os.kill(os.getpid(), signal.SIGKILL)
    return original(path, write)
original, checkpoints.write_atomically_with = checkpoints.write_atomically_with, write_half_then_die
train_one_run("dqn", 0, 300, Path(sys.argv[2]), Path(sys.argv[3]))
"""


@pytest.mark.parametrize("write, cut", [(3, "replay_buffer_200_steps.pkl"), (4, "model_200_steps.zip")])
def test_a_kill_inside_a_checkpoint_write_leaves_a_run_that_resumes_from_the_last_complete_one(tmp_path, write, cut):
    """The DQN checkpoint at step 100 is written (its buffer: write 1, its model: write 2); the
    one at 200 is cut inside its buffer (write 3) or its model (write 4) by a SIGKILL."""
    run, config = tmp_path / "run", tiny_dqn_config(tmp_path / "dqn.yml")
    child = subprocess.run([sys.executable, "-c", KILL_INSIDE_WRITE, str(write), str(run), str(config)],
                           capture_output=True)
    assert child.returncode == -signal.SIGKILL, child.stderr.decode()
    folder = run / CHECKPOINTS
    assert (folder / (cut + PARTIAL_SUFFIX)).exists() and not (folder / cut).exists()  # never cut under its name
    info = train_one_run("dqn", 0, 300, run, config)
    assert info["resumed_from"] == "model_100_steps.zip" and info["steps"] == 300
    assert sorted(p.name for p in folder.iterdir()) == ["model_300_steps.zip", "replay_buffer_300_steps.pkl"]
    model = load_model("dqn", folder / "model_300_steps.zip")
    model.load_replay_buffer(folder / "replay_buffer_300_steps.pkl")
    # SB3 stores a step's transition after its callbacks, so the checkpoint at 100 holds 99 of them
    assert model.replay_buffer.size() == 300 - 1
    assert list((run / LOGS / "from-100").glob("events.out.tfevents.*"))  # TensorBoard's log beside the CSV
    assert (run / LOGS / "from-100" / "progress.csv").exists()


def _zip(path: Path) -> None:
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("data", "{}")


def test_an_incomplete_checkpoint_is_skipped_for_the_last_complete_one(tmp_path, monkeypatch):
    import train.checkpoints as checkpoints

    monkeypatch.setattr(checkpoints, "checked_model_data", lambda algo, path: {})
    folder = tmp_path / CHECKPOINTS
    folder.mkdir()
    for steps in (100, 200, 400):
        (folder / f"replay_buffer_{steps}_steps.pkl").write_bytes(b"buffer")
    _zip(folder / "model_100_steps.zip")
    (folder / "model_200_steps.zip").write_bytes(b"")  # a run killed before the writes were atomic
    _zip(folder / "model_300_steps.zip")  # a model without its buffer: complete for PPO only
    (folder / "model_400_steps.zip").write_bytes(b"PK\x03\x04")  # the start of a zip, cut
    (folder / "model_500_steps.zip.partial").write_bytes(b"PK")  # a killed atomic write
    with pytest.warns(UserWarning, match="'model_400_steps.zip', 'model_300_steps.zip', 'model_200_steps.zip'"):
        assert latest_checkpoint(tmp_path, "dqn") == folder / "model_100_steps.zip"
    with pytest.warns(UserWarning, match=r"\['model_400_steps.zip'\] skipped"):
        assert latest_checkpoint(tmp_path, "ppo") == folder / "model_300_steps.zip"


def test_a_ppo_run_resumed_as_dqn_is_refused_naming_the_file(tmp_path, capsys):
    (tmp_path / "run" / CHECKPOINTS).mkdir(parents=True)
    shutil.copy(shipped_path("ppo"), tmp_path / "run" / CHECKPOINTS / "model_100_steps.zip")
    err = one_line_error(capsys, ["train", "--algo", "dqn", "--out", str(tmp_path / "run"), "--steps", "100",
                                  "--config", str(tiny_dqn_config(tmp_path / "dqn.yml"))])
    assert "model_100_steps.zip: a ppo model, not dqn" in err


def test_a_checkpoint_that_does_not_fit_the_config_is_refused_naming_the_file(tmp_path, capsys):
    run = tmp_path / "run"
    train_one_run("dqn", 0, 100, run, tiny_dqn_config(tmp_path / "dqn.yml"))
    err = one_line_error(capsys, ["train", "--algo", "dqn", "--out", str(run), "--steps", "200",
                                  "--config", str(tiny_dqn_config(tmp_path / "dqn2.yml", frame_stack=2))])
    assert "model_100_steps.zip: does not fit this run's config" in err


# --- item 5: two runs into one directory -----------------------------------------------------------

def test_a_second_train_into_a_busy_out_exits_2_naming_the_holder(tmp_path, capsys):
    from filelock import FileLock

    run = tmp_path / "run"
    run.mkdir()
    run.joinpath(LOCK_HOLDER_FILE).write_text("pid 4242 on elsewhere\n")
    with FileLock(run / LOCK_FILE, timeout=0):  # another run trains into it
        err = one_line_error(capsys, ["train", "--algo", "dqn", "--out", str(run), "--steps", "100",
                                      "--config", str(tiny_dqn_config(tmp_path / "dqn.yml"))])
    assert "in use by another run (pid 4242 on elsewhere)" in err
    assert sorted(p.name for p in run.iterdir()) == [LOCK_FILE, LOCK_HOLDER_FILE]  # nothing written


# --- item 8 and the wrong-algorithm loads: model files that do not fit ------------------------------

class _OtherEnv(gym.Env):
    """An env of another observation shape or another action space than the handover env's."""

    def __init__(self, width: int | tuple = 40, actions: int = 2):
        shape = (width,) if isinstance(width, int) else width
        self.observation_space = gym.spaces.Box(-1.0, 1.0, shape, np.float32)
        self.action_space = gym.spaces.Discrete(actions)

    def reset(self, seed=None, options=None):
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action):
        return np.zeros(self.observation_space.shape, np.float32), 0.0, True, False, {}


def test_a_model_of_another_observation_shape_is_refused_at_load_before_run_json(tmp_path, capsys):
    from stable_baselines3 import PPO

    PPO("MlpPolicy", _OtherEnv(), n_steps=8, batch_size=8, device="cpu").save(tmp_path / "other.zip")
    with pytest.raises(ValueError, match=r"other.zip: observation shape \(40,\), not the env's features"):
        make_agent(f"ppo:{tmp_path / 'other.zip'}")
    one_line_error(capsys, ["eval", "--suite", "paper", "--policy", f"ppo:{tmp_path / 'other.zip'}",
                            "--out", str(tmp_path / "eval")])
    assert not (tmp_path / "eval" / "run.json").exists()


def test_a_window_modes_model_loads_and_another_window_shape_is_refused(tmp_path):
    """A model of the raw electrodes' window (5, 3, 20) loads (its decision file says what it
    sees); a (5, 3, 19) or (5, 17) window is no observation of the env's and is refused."""
    from stable_baselines3 import PPO

    from train.agent_policy import load_model

    PPO("MlpPolicy", _OtherEnv((5, 3, 20)), n_steps=8, batch_size=8, device="cpu").save(tmp_path / "raw.zip")
    assert load_model("ppo", tmp_path / "raw.zip").observation_space.shape == (5, 3, 20)
    for shape in ((5, 3, 19), (5, 17)):
        PPO("MlpPolicy", _OtherEnv(shape), n_steps=8, batch_size=8, device="cpu").save(tmp_path / "bad.zip")
        with pytest.raises(ValueError, match=r"bad.zip: observation shape .*or a window mode's"):
            load_model("ppo", tmp_path / "bad.zip")


def test_a_model_of_another_action_space_is_refused_at_load(tmp_path):
    from stable_baselines3 import PPO

    PPO("MlpPolicy", _OtherEnv(31, 3), n_steps=8, batch_size=8, device="cpu").save(tmp_path / "three.zip")
    with pytest.raises(ValueError, match=r"three.zip: action space Discrete\(3\), the env's is Discrete\(2\)"):
        make_agent(f"ppo:{tmp_path / 'three.zip'}")


@pytest.mark.parametrize("asked, file", [("ppo", "dqn"), ("dqn", "ppo"), ("recurrent-ppo", "ppo"),
                                         ("ppo", "recurrent-ppo")])
def test_a_model_loaded_as_another_algorithm_is_refused_naming_it(asked, file, capsys):
    with pytest.raises(ValueError, match=f"{file}.zip: a {file} model, not {asked}"):
        make_agent(f"{asked}:{shipped_path(file)}")


def test_a_file_that_is_no_model_is_refused_naming_it(tmp_path):
    (tmp_path / "empty.zip").write_bytes(b"")
    with pytest.raises(ValueError, match="empty.zip: not a Stable-Baselines3 model file"):
        make_agent(f"ppo:{tmp_path / 'empty.zip'}")


# --- classifier files ------------------------------------------------------------------------------

def _classifier_copy(tmp_path: Path, **meta_changes) -> Path:
    pt = tmp_path / "classifier.pt"
    shutil.copy(shipped_path("classifier"), pt)
    meta = json.loads(shipped_path("classifier").with_suffix(".json").read_text()) | meta_changes
    pt.with_suffix(".json").write_text(json.dumps(meta))
    return pt


@pytest.mark.parametrize("damage, message", [
    (lambda pt: _classifier_copy(pt.parent, inputs=31), "inputs must be frames x 360 = 360"),
    (lambda pt: _classifier_copy(pt.parent, frames=0), "frames must be an integer >= 1"),
    (lambda pt: _classifier_copy(pt.parent, frames=2), "frames must be 1 with observation 'raw_changes'"),
    (lambda pt: _classifier_copy(pt.parent, observation={"observation": "pixels", "window": 81}),
     "observation must be"),
    (lambda pt: _classifier_copy(pt.parent, observation={"observation": "raw_changes", "window": 5}),
     r"window must be an integer in \[17"),
    (lambda pt: _classifier_copy(pt.parent, threshold=1.5), r"threshold must be a number in \[0, 1\)"),
    (lambda pt: _classifier_copy(pt.parent, mean=[0.0] * 3), "mean must be a list of 360 numbers"),
    (lambda pt: pt.write_bytes(pt.read_bytes()[:1000]), "classifier.pt: not the state dict"),
    (lambda pt: pt.with_suffix(".json").write_text('{"inputs": 124,'), "classifier.json: not readable JSON"),
    (lambda pt: pt.with_suffix(".json").write_text("[1, 2]"), "classifier.json: must hold a JSON object"),
])
def test_a_damaged_classifier_file_is_a_one_line_error_naming_it(tmp_path, capsys, damage, message):
    pt = _classifier_copy(tmp_path)
    damage(pt)
    with pytest.raises(ValueError, match=message):
        make_agent(f"classifier:{pt}")
    assert message.replace("\\", "").split(": ")[-1][:12] in one_line_error(
        capsys, ["eval", "--suite", "paper", "--policy", f"classifier:{pt}", "--out", str(tmp_path / "eval")])


# --- item 9: a torn last line of evaluations.jsonl --------------------------------------------------

def test_an_append_after_a_torn_last_line_cuts_it_and_read_log_reads_on(tmp_path):
    log = tmp_path / "evaluations.jsonl"
    log.write_text('{"timesteps": 1}\n{"timesteps": 2}\n{"timest')  # a kill cut the third line
    with pytest.warns(UserWarning, match="torn last line"):
        append_entry(log, {"timesteps": 3})
    assert log.read_text() == '{"timesteps": 1}\n{"timesteps": 2}\n{"timesteps": 3}\n'
    assert [e["timesteps"] for e in read_log(log)] == [1, 2, 3]


def test_read_log_skips_a_bad_line_and_reads_the_later_ones(tmp_path):
    log = tmp_path / "evaluations.jsonl"
    log.write_text('{"timesteps": 1}\n{"timesteps": 2}{"timesteps": 3}\n[4]\n{"timesteps": 5}\n')
    with pytest.warns(UserWarning, match=r"line\(s\) \[2, 3\]"):
        assert [e["timesteps"] for e in read_log(log)] == [1, 5]


# --- item 11: options that would be ignored -----------------------------------------------------------

@pytest.mark.parametrize("argv, named", [
    (["--algo", "classifier", "--seeds", "3,4", "--steps", "50", "--config", "/nonexistent.yml", "--backend", "ray"],
     "does not use --seeds, --steps, --config, --backend ray"),
    (["--algo", "classifier", "--address", "127.0.0.1:1"], "does not use --address"),
    (["--algo", "ppo", "--backend", "ray"], "give --seeds"),
    (["--algo", "ppo", "--address", "127.0.0.1:1"], "give --backend ray"),
])
def test_train_options_that_would_be_ignored_are_refused(tmp_path, capsys, monkeypatch, argv, named):
    import train.classifier
    import train.training_run

    started = []
    monkeypatch.setattr(train.classifier, "train_classifier", lambda *a, **k: started.append("classifier") or {})
    monkeypatch.setattr(train.training_run, "run", lambda *a, **k: started.append("run") or {})
    assert named in one_line_error(capsys, ["train", *argv, "--out", str(tmp_path / "run")])
    assert started == []


# --- config files: every fault one line naming the key ------------------------------------------------

def _config_text(algo="ppo", entry=None, section=None, drop=()) -> str:
    data = yaml.safe_load((CONFIG_DIR / CONFIG_FILES[algo]).read_text())
    data[ENV_ID].update(entry or {})
    data["handover_train"].update(section or {})
    for key in drop:
        data[ENV_ID].pop(key)
    return yaml.safe_dump(data)


CONFIG_FAULTS = {  # name: (file text, what the one line must say)
    "empty": ("", "must be a mapping"),
    "a scalar": ("3\n", "must be a mapping"),
    "invalid YAML": ("a: [1,\n", "not valid YAML"),
    "handover_train null": (f"{ENV_ID}: {{n_timesteps: 100}}\nhandover_train: null\n",
                            "handover_train must be a mapping"),
    "unknown settings key": (_config_text(section={"eval_fre": 100}), "unknown key(s) ['eval_fre']"),
    "unknown algorithm key": (_config_text(entry={"n_step": 100}), "unknown key(s) ['n_step']"),
    "unknown top-level key": (_config_text() + "handover_gym/ShadowHandover-v0: {}\n", "unknown key(s)"),
    "eval_freq often": (_config_text(section={"eval_freq": "often"}), "eval_freq must be an integer >= 1"),
    "checkpoint_freq 0": (_config_text(section={"checkpoint_freq": 0}), "checkpoint_freq must be an integer >= 1"),
    "no n_timesteps": (_config_text(drop=("n_timesteps",)), "n_timesteps is missing"),
    "learning_rate fast": (_config_text(entry={"learning_rate": "fast"}), "learning_rate must be a number > 0"),
    "misspelt env_wrapper": (_config_text(entry={"env_wrapper": "train.wrappers.CollapseAfterReleas"}),
                             "env_wrapper must be an importable dotted name"),
    "n_envs two": (_config_text(entry={"n_envs": "two"}), "n_envs must be an integer >= 1"),
    "release_prior abc": (_config_text(section={"release_prior": "abc"}), "release_prior must be a number in (0, 0.5)"),
    "eval_episodes beyond the suite": (_config_text(section={"eval_episodes": 10**6}), "eval_episodes: episodes must be"),
    "gamma 1.5": (_config_text(entry={"gamma": 1.5}), "gamma must be a number in (0, 1]"),
    "a bool for an integer": (_config_text(entry={"n_epochs": True}), "n_epochs must be an integer"),
    "policy of another algorithm": (_config_text(entry={"policy": "MlpLstmPolicy"}), "policy must be one of"),
    "env_kwargs unknown key": (_config_text(entry={"env_kwargs": {"observaton": "features"}}),
                               "env_kwargs: unknown key(s) ['observaton']"),
    "frame_stack -1": (_config_text(entry={"frame_stack": -1}), "frame_stack must be an integer >= 0"),
    "frames of a window mode": (_config_text(entry={"frame_stack": 4, "env_kwargs": {"observation": "forces"}}),
                                "frame_stack must be 0, 1 or null with observation 'forces'"),
}


@pytest.mark.parametrize("fault", list(CONFIG_FAULTS))
def test_a_bad_config_is_a_one_line_error_naming_the_key(tmp_path, capsys, fault):
    text, message = CONFIG_FAULTS[fault]
    path = tmp_path / "bad.yml"
    path.write_text(text)
    with pytest.raises(ValueError) as raised:
        load_config("ppo", path)
    assert message in str(raised.value) and str(path) in str(raised.value)
    assert message in one_line_error(capsys, ["train", "--algo", "ppo", "--out", str(tmp_path / "run"),
                                              "--config", str(path)])
    assert not (tmp_path / "run").exists()  # refused before anything is written


def test_a_missing_config_file_is_named(tmp_path, capsys):
    assert "config: no file /nonexistent.yml" in one_line_error(
        capsys, ["train", "--algo", "ppo", "--out", str(tmp_path / "run"), "--config", "/nonexistent.yml"])


@pytest.mark.parametrize("algo, file", [("ppo", "ppo.yml"), ("dqn", "dqn.yml"), ("dqn", "dqn_release_time.yml"),
                                        ("recurrent-ppo", "recurrent_ppo.yml")])
def test_the_shipped_configs_pass_the_checks(algo, file):
    hyperparams, settings = load_config(algo, CONFIG_DIR / file)
    assert hyperparams["n_timesteps"] >= 1 and settings["eval_freq"] >= 1


# --- the training soak (short version of `handover soak --train`) -----------------------------------

def test_a_training_run_killed_twice_and_resumed_is_complete(tmp_path):
    from eval.bench.soak_train import write_train_soak

    figures = write_train_soak(tmp_path, kills=2, seed=1)
    assert figures["kills"] == 2
    assert figures["checkpoints_monotonic"] and figures["evaluations_complete_and_monotonic"], figures
    assert figures["ends_with_its_last_checkpoint"] and figures["partial_files_left"] == [], figures
    assert figures["final_model_steps"] == figures["steps"]
    assert json.loads((tmp_path / "train_soak.json").read_text()) == figures
