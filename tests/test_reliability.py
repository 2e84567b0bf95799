"""Reliability (issue 12): one run per output directory, records checked on resume, atomic
writes, bounded worker processes."""

import json

import pytest
from filelock import FileLock

from eval import harness
from eval.harness import (EPISODES_FILE, LOCK_FILE, LOCK_HOLDER_FILE, RUN_FILE, RunDirectoryInUse, evaluate,
                          worker_processes)
from handover_gym.objects import ObjectSpec
from handover_gym.scenarios import Scenario

QUIET = [Scenario(ObjectSpec("cube"), (), duration=0.5), Scenario(ObjectSpec("cube"), (), duration=0.6)]


def run_quiet(out_dir, **kwargs):
    return evaluate(QUIET, ["never"], out_dir, progress=False, **kwargs)


@pytest.fixture(scope="module")
def quiet_run(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("quiet")
    return out_dir, run_quiet(out_dir)


def test_a_second_run_into_a_held_directory_is_refused_naming_the_holder(tmp_path):
    tmp_path.joinpath(LOCK_HOLDER_FILE).write_text("pid 4242 on elsewhere\n")
    with FileLock(tmp_path / LOCK_FILE, timeout=0):  # another run plays into tmp_path
        with pytest.raises(RunDirectoryInUse, match="in use by another run.*pid 4242"):
            run_quiet(tmp_path)
    assert not (tmp_path / EPISODES_FILE).exists() and not (tmp_path / RUN_FILE).exists()
    run_quiet(tmp_path)  # the lock is free again: the run goes on
    assert len((tmp_path / EPISODES_FILE).read_text().splitlines()) == len(QUIET)


@pytest.mark.parametrize("bad_line", ['123', '{"policy": "never", "index": 1}', '"text"', '[1, 2]',
                                      '{"policy": "never", "index": 1, "status": "held"}'])
def test_a_line_that_is_no_complete_record_is_played_again(quiet_run, tmp_path, bad_line):
    original_dir, summary = quiet_run
    tmp_path.joinpath(RUN_FILE).write_bytes((original_dir / RUN_FILE).read_bytes())
    first = (original_dir / EPISODES_FILE).read_text().splitlines()[0]
    tmp_path.joinpath(EPISODES_FILE).write_text(f"{first}\n{bad_line}\n")
    with pytest.warns(UserWarning, match=r"line\(s\) \[2\]"):
        assert run_quiet(tmp_path) == summary
    lines = (tmp_path / EPISODES_FILE).read_text().splitlines()
    assert lines[0] == first and sorted(json.loads(line)["index"] for line in lines) == [0, 1]


def test_a_record_of_another_seed_is_refused(quiet_run, tmp_path):
    original_dir, _ = quiet_run
    tmp_path.joinpath(RUN_FILE).write_bytes((original_dir / RUN_FILE).read_bytes())
    record = json.loads((original_dir / EPISODES_FILE).read_text().splitlines()[0])
    tmp_path.joinpath(EPISODES_FILE).write_text(json.dumps(record | {"seed": 99}) + "\n")
    with pytest.raises(ValueError, match=r"line 1: episode \('never', 0\) \(seed 99\) is not part of this run"):
        run_quiet(tmp_path)


def test_an_unreadable_run_file_is_named(tmp_path):
    tmp_path.joinpath(RUN_FILE).write_text("")
    with pytest.raises(ValueError, match=f"{RUN_FILE} is not readable JSON"):
        run_quiet(tmp_path)


def test_files_are_written_whole_or_not_at_all(tmp_path, monkeypatch):
    target = tmp_path / "run.json"
    target.write_text("old\n")

    def rename_fails(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(harness.os, "replace", rename_fails)
    with pytest.raises(OSError, match="disk full"):
        harness._write_atomically(target, b"new\n")
    assert target.read_text() == "old\n"


@pytest.mark.parametrize("seed", [-1, 1.5, True, "0"])
def test_a_bad_seed_is_refused_before_anything_is_written(tmp_path, seed):
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        run_quiet(tmp_path / "run", seed=seed)
    assert not (tmp_path / "run").exists()


def test_workers_are_capped_at_the_cores_available(monkeypatch):
    monkeypatch.setattr(harness, "available_cores", lambda: 2)
    assert worker_processes(999, 200) == 2
    assert worker_processes(999, 1) == 1
    assert worker_processes(1, 200) == 1
