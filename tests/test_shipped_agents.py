"""The shipped agents are the files they were: each listed with its SHA-256 beside it (``SHA256SUMS``,
``sha256sum -c`` reads it), and each loads as it is (its zip pickles module paths -- ``train.critic``,
``train.normalize`` -- that must keep importing wherever the code moves)."""

import hashlib
from pathlib import Path

import pytest

from train.agent_policy import AGENTS, load_model, make_agent
from train.classifier import ClassifierPolicy

ROOT = Path(__file__).resolve().parents[1]
# the shipped agents; the v2 agents trained on recordings, the v2 classifier and v3's classifier of the
# features, kept as the comparison's references
SHIPPED_DIRS = (ROOT / "train" / "agents", ROOT / "docs" / "comparison" / "replay" / "agents",
                ROOT / "docs" / "comparison" / "v2", ROOT / "docs" / "comparison" / "v3" / "agents")
MANIFEST = "SHA256SUMS"


def listed(directory: Path) -> dict[str, str]:
    """The manifest's ``{file name: sha256}``."""
    entries = {}
    for line in (directory / MANIFEST).read_text().splitlines():
        digest, name = line.split(maxsplit=1)
        entries[name] = digest
    return entries


def unlisted_or_changed(directory: Path) -> list[str]:
    entries = listed(directory)
    files = {path.name for path in directory.iterdir() if path.is_file() and path.name != MANIFEST}
    found = [f"{name}: not listed" for name in sorted(files - set(entries))]
    found += [f"{name}: listed, missing" for name in sorted(set(entries) - files)]
    found += [f"{name}: sha256 changed" for name in sorted(files & set(entries))
              if hashlib.sha256((directory / name).read_bytes()).hexdigest() != entries[name]]
    return found


@pytest.mark.parametrize("directory", SHIPPED_DIRS, ids=lambda d: str(d.relative_to(ROOT)))
def test_every_shipped_file_is_the_one_listed(directory):
    assert unlisted_or_changed(directory) == []


def test_the_manifest_check_sees_a_changed_and_an_unlisted_file(tmp_path):
    (tmp_path / "ppo.zip").write_bytes(b"model")
    (tmp_path / MANIFEST).write_text(f"{hashlib.sha256(b'model').hexdigest()}  ppo.zip\n")
    assert unlisted_or_changed(tmp_path) == []
    (tmp_path / "ppo.zip").write_bytes(b"model, saved again")
    (tmp_path / "dqn.zip").write_bytes(b"new")
    assert unlisted_or_changed(tmp_path) == ["dqn.zip: not listed", "ppo.zip: sha256 changed"]


SHIPPED_MODELS = sorted(path for directory in SHIPPED_DIRS for path in directory.iterdir()
                        if path.suffix in (".zip", ".pt"))


@pytest.mark.parametrize("path", SHIPPED_MODELS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_shipped_model_loads(path):
    if path.suffix == ".pt":
        policy = ClassifierPolicy.load(path)
        assert policy.threshold is not None
    else:
        model = load_model(path.stem, path)
        assert model.observation_space.shape is not None


SHIPPED_NAMES = [name for name in AGENTS if any(p.stem == name for p in SHIPPED_MODELS if p.parent == SHIPPED_DIRS[0])]


@pytest.mark.parametrize("name", SHIPPED_NAMES)
def test_every_shipped_agent_loads_by_name(name):
    assert make_agent(name).name == name


def test_the_shipped_agents_are_the_ones_the_docs_name():
    assert SHIPPED_NAMES == ["ppo", "dqn", "qr-dqn", "recurrent-ppo", "classifier"]
