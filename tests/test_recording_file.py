"""Recordings a researcher can share and trust: the file holds data only (a crafted payload never
runs), a recording of another world is refused, impossible content is refused, and every broken
file is one line with exit 2 through each public entry point (``handover_gym.replay.recording_file``,
``handover_gym.replay.state_codec``)."""

import json
import pickle
import shutil

import gymnasium as gym
import h5py
import numpy as np
import pytest

import handover_gym  # noqa: F401  (registers the environments)
from handover_gym import person, replay
from handover_gym.replay import fingerprint
from handover_gym.replay import recording_file
from handover_gym.replay import snapshot
from handover_gym.replay import state_codec
from handover_gym.replay.recording_file import RecordingError
from test_replay import short_scenario
from test_replay_training import _replay_config


@pytest.fixture(scope="module")
def recorded_file(tmp_path_factory):
    """Two labelled episodes with snapshots (one pull, one without) in a recording file."""
    dataset = replay.record([short_scenario(0), short_scenario(4)], [20, 24])
    path = tmp_path_factory.mktemp("recording") / "two.h5"
    recording_file.save(dataset, path)
    return path


@pytest.fixture
def copy(recorded_file, tmp_path):
    """A private copy of the recording, to edit."""
    target = tmp_path / "edited.h5"
    shutil.copy(recorded_file, target)
    return target


class _WritesMarker:
    """A pickle payload: unpickling it creates ``marker`` (what a hostile file would do)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _entry_points(path, tmp_path):
    """Every public way to open a recording, each as a callable that raises or returns an exit code."""
    from eval.labelled import main as labelled_main
    from train.replay_vec_env import ReplaySB3VecEnv

    return {
        "recording_file.load": lambda: recording_file.load(path),
        "eval.labelled": lambda: labelled_main(["--recording", str(path), "--policy", "never", "--out", str(tmp_path / "l")]),
        "gym.make ReplayHandover-v0": lambda: gym.make("handover_gym/ReplayHandover-v0", dataset=str(path)),
        "ReplaySB3VecEnv": lambda: ReplaySB3VecEnv(str(path), num_envs=2),
        "train.episodes.load_validation": lambda: __import__("train.episodes", fromlist=["x"]).load_validation(path, 1),
    }


@pytest.mark.parametrize("name", ["recording.h5", "recording.pkl"])
def test_a_crafted_pickle_never_runs_through_any_entry_point(tmp_path, name):
    marker = tmp_path / "marker"
    path = tmp_path / name
    path.write_bytes(pickle.dumps({"format": "handover_gym.replay/1", "episodes": [_WritesMarker(marker)]}))
    for entry, call in _entry_points(path, tmp_path).items():
        try:
            result = call()
        except ValueError as err:
            assert "pickle" in str(err) or "not an HDF5" in str(err), (entry, err)
        else:
            assert result == 2, entry  # eval.labelled's exit code
        assert not marker.exists(), f"{entry} ran the file's code"


def test_a_snapshot_blob_naming_any_other_class_is_refused_and_builds_nothing(recorded_file):
    episode = recording_file.load(recorded_file).episodes[0]
    step = min(episode.snapshots)
    for hostile in ("os.system", "builtins.eval", "handover_gym.env.ShadowHandoverEnv"):
        header = json.dumps({"tree": {"object": hostile, "fields": {}, "id": 0}, "arrays": []}).encode()
        episode.snapshots[step] = __import__("zlib").compress(len(header).to_bytes(8, "little") + header)
        with pytest.raises(ValueError, match="is not among the allowed"):
            episode.snapshot_at_or_before(step)
    episode.snapshots[step] = __import__("zlib").compress(pickle.dumps(_WritesMarker("/nonexistent/x")))
    with pytest.raises(ValueError, match=f"episode {episode.index}: snapshot at step {step}"):
        episode.snapshot_at_or_before(step)


def test_the_codec_keeps_shared_references_exact_floats_and_every_array():
    shared = snapshot.BioTacParams()
    window = np.zeros(3)
    tree = {"a": [shared, shared], "w": [window, window], "big": 2 ** 100 + 1, "x": 0.1 + 0.2, "nan": float("nan"),
            "arr": np.arange(6, dtype=np.int32).reshape(2, 3), "t": (1, "s", None), 3: {"k": np.float32([1.5])}}
    back = state_codec.decode(state_codec.encode(tree, snapshot.SNAPSHOT_CLASSES), snapshot.SNAPSHOT_CLASSES)
    assert back["a"][0] is back["a"][1] and back["a"][0] == shared and back["w"][0] is back["w"][1]
    assert back["big"] == 2 ** 100 + 1 and back["x"] == 0.1 + 0.2 and np.isnan(back["nan"])
    assert back["arr"].dtype == np.int32 and np.array_equal(back["arr"], tree["arr"]) and back["t"] == (1, "s", None)
    assert back[3]["k"].dtype == np.float32
    with pytest.raises(TypeError, match="cannot store"):
        state_codec.encode({"f": open}, snapshot.SNAPSHOT_CLASSES)


def test_a_recording_of_a_changed_world_is_refused_in_one_line_naming_both(recorded_file, monkeypatch):
    monkeypatch.setattr(person, "RETRACT_SPEED_M_PER_S", person.RETRACT_SPEED_M_PER_S * 1.01)
    fingerprint.world_constants.cache_clear()
    try:
        with pytest.raises(RecordingError) as refused:
            recording_file.load(recorded_file)
    finally:
        monkeypatch.undo()
        fingerprint.world_constants.cache_clear()
    message = str(refused.value)
    assert "\n" not in message and message.count("world ") == 2 and "record it anew" in message
    recording_file.load(recorded_file)  # the world restored: read again


def test_a_recording_of_an_earlier_world_is_read_only_where_this_world_names_it(copy, monkeypatch):
    """A recording whose world differs is refused, unless ``READS_RECORDINGS_OF`` holds exactly
    the pair (its world, this code's world); a pair naming another current world does not open it."""
    stored = "ab" * 32
    with h5py.File(copy, "r+") as f:
        current = recording_file.world_fingerprint(json.loads(f.attrs["env_kwargs"])).sha256
        f.attrs["fingerprint"] = stored
    with pytest.raises(RecordingError, match="record it anew"):
        recording_file.load(copy)
    monkeypatch.setattr(fingerprint, "READS_RECORDINGS_OF", {(stored, "cd" * 32): "another world"})
    with pytest.raises(RecordingError, match="record it anew"):
        recording_file.load(copy)
    monkeypatch.setattr(fingerprint, "READS_RECORDINGS_OF", {(stored, current): "checked"})
    assert recording_file.load(copy).episodes


def test_an_interface_constant_leaves_the_world_as_it_was(monkeypatch):
    """The observation interface's names are out of the hash; a world constant beside them is in it."""
    from handover_gym import observations

    before = fingerprint.world_constants()
    try:
        monkeypatch.setattr(observations, "OBSERVATION_MODES", observations.OBSERVATION_MODES + ("pixels",))
        fingerprint.world_constants.cache_clear()
        assert fingerprint.world_constants() == before
        monkeypatch.setattr(observations, "COUNT_SCALE", observations.COUNT_SCALE * 2)
        fingerprint.world_constants.cache_clear()
        assert fingerprint.world_constants() != before
    finally:
        monkeypatch.undo()
        fingerprint.world_constants.cache_clear()


def test_a_recording_of_another_code_version_is_refused(copy):
    with h5py.File(copy, "r+") as f:
        f.attrs["code_version"] = "0.0.9"
    with pytest.raises(RecordingError, match=r"handover_gym 0\.0\.9.*not by this code's"):
        recording_file.load(copy)


@pytest.mark.parametrize("content", [b"", b"\x89HDF\r\n\x1a\n" + b"\0" * 40, bytes(range(256)) * 8,
                                     json.dumps({"format": "handover_gym.recording/2"}).encode()],
                         ids=["empty", "bare-hdf5-signature", "random-bytes", "json"])
def test_a_file_that_is_not_a_recording_is_one_line(tmp_path, content):
    path = tmp_path / "bad.h5"
    path.write_bytes(content)
    with pytest.raises(RecordingError) as refused:
        recording_file.load(path)
    assert "\n" not in str(refused.value) and str(path) in str(refused.value)


def test_a_truncated_recording_is_one_line(copy):
    data = copy.read_bytes()
    copy.write_bytes(data[:len(data) // 2])
    with pytest.raises(RecordingError, match=str(copy)):
        recording_file.load(copy)


def _edit(path, action):
    with h5py.File(path, "r+") as f:
        action(f)


def _set(name, index, value):
    def action(f):
        data = f[name][()]
        data[index] = value
        del f[name]
        f.create_dataset(name, data=data)
    return action


@pytest.mark.parametrize("edit, message", [
    (lambda f: f.__delitem__("labels/reward"), "no field 'labels/reward'"),
    (lambda f: f.attrs.__delitem__("stride"), "no attribute 'stride'"),
    (_set("episodes/end_status", 0, "banana"), "end_status' is 'banana'"),
    (_set("labels/status", 3, 99), "status outside"),
    (_set("labels/reward", 5, np.nan), "labels/reward' at step 5"),
    (_set("labels/reward", 5, 100.0), "labels/reward' at step 5 is 100.0"),
    (_set("observations/forces", (7, 2), np.nan), "non-finite force"),
    (_set("episodes/end_reward", 1, np.nan), "end_reward"),
], ids=["missing-field", "missing-attribute", "banana-status", "status-code", "nan-reward", "reward-100",
        "nan-force", "nan-end-reward"])
def test_edited_content_is_refused_naming_the_field(copy, edit, message):
    _edit(copy, edit)
    with pytest.raises(RecordingError, match=message) as refused:
        recording_file.load(copy)
    assert "\n" not in str(refused.value)


def test_labels_edited_to_handover_everywhere_are_refused(copy):
    def every_step_a_handover(f):
        status = f["labels/status"][()]
        status[:] = recording_file.LABEL_STATUSES.index("handover")
        del f["labels/status"]
        f.create_dataset("labels/status", data=status)
    _edit(copy, every_step_a_handover)
    with pytest.raises(RecordingError, match="latency_s' is not release time less pull onset"):
        recording_file.load(copy)


def test_label_arrays_cut_short_are_refused(copy):
    def cut(f):
        data = f["labels/played"][()][:-3]
        del f["labels/played"]
        f.create_dataset("labels/played", data=data)
    _edit(copy, cut)
    with pytest.raises(RecordingError, match="labels/played' has .* rows, the labelled episodes need"):
        recording_file.load(copy)


def test_the_cli_turns_a_broken_recording_into_exit_2_and_one_line(tmp_path, capsys):
    from eval.labelled import main as labelled_main

    path = tmp_path / "broken.h5"
    path.write_bytes(b"not a recording")
    assert labelled_main(["--recording", str(path), "--policy", "never", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "not an HDF5 recording" in err


def test_a_training_run_on_a_broken_recording_is_exit_2(tmp_path, capsys):
    from eval.cli import main

    bad, marker = tmp_path / "train.h5", tmp_path / "marker"
    bad.write_bytes(pickle.dumps([_WritesMarker(marker)]))  # a crafted training set
    config = _replay_config("ppo", tmp_path, str(bad), bad)
    code = main(["train", "--algo", "ppo", "--seed", "0", "--out", str(tmp_path / "run"), "--config", str(config)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.count("\n") == 0 and "pickle" in err, err
    assert not marker.exists()  # handover train never ran the file's code


def test_a_recording_exports_to_a_minari_dataset_that_minari_loads(recorded_file, tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    from handover_gym.replay.minari_export import export_minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    export_minari(recorded_file, "handover/two-v0")
    loaded = minari.load_dataset("handover/two-v0")
    recorded = recording_file.load(recorded_file).episodes
    assert loaded.total_episodes == len(recorded)
    for episode, data in zip(recorded, loaded.iterate_episodes()):
        assert np.array_equal(data.observations, episode.observations())
        assert (data.actions == 0).all() and data.rewards[-1] == episode.end_reward and data.terminations[-1]
        statuses = np.array(recording_file.LABEL_STATUSES)[data.infos["release_status"][:-1]]
        assert list(statuses) == list(episode.labels.status)
        assert np.array_equal(data.infos["release_reward"][:-1], episode.labels.reward)
    assert "world fingerprint" in loaded.storage.metadata["description"]


class _ShapeProbe:
    """A policy that remembers the shapes of the observations it is given, and never releases."""

    shapes = set()

    def reset(self):
        pass

    def act(self, observation):
        self.shapes.add(np.shape(observation))
        return 0


def test_labelled_scoring_plays_the_observation_mode_asked_for_and_refuses_no_policy(recorded_file, tmp_path,
                                                                                      monkeypatch):
    import eval.labelled as labelled

    monkeypatch.setattr(labelled, "make_policy", lambda name: _ShapeProbe())
    result = labelled.evaluate_labelled(recorded_file, ["probe"], tmp_path / "o", observation="forces", window=3)
    assert _ShapeProbe.shapes == {(3, 18)} and result["observation"] == "forces"
    assert result["recording_sha256"] and result["summaries"]["probe"]["episodes"] == 2
    assert labelled.main(["--recording", str(recorded_file), "--policy", ",", "--out", str(tmp_path / "p")]) == 2
    with pytest.raises(ValueError, match="window must be"):
        labelled.evaluate_labelled(recorded_file, ["never"], tmp_path / "q", observation="forces", window=0)
