"""The layers: each top-level folder imports only the folders below it (read from the source with ``ast``)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Bottom to top; a package may import itself and the packages listed with it.  The one place the
# layer table lives (the README's layout table describes the same folders).
LAYERS = {
    "handover_gym": set(),
    "baselines": {"handover_gym"},
    "train": {"handover_gym"},
    "eval": {"handover_gym", "baselines", "train"},
}


def _imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def layer_violations(root: Path = ROOT) -> list[str]:
    found = []
    for package, allowed in LAYERS.items():
        for path in sorted((root / package).rglob("*.py")):
            for name in sorted(_imported_packages(path) & set(LAYERS)):
                if name != package and name not in allowed:
                    found.append(f"{path.relative_to(root)} imports {name}")
    return found


def test_no_layer_imports_a_higher_one():
    assert layer_violations() == []


def test_the_check_sees_an_upward_import(tmp_path):
    for package in LAYERS:
        (tmp_path / package).mkdir()
    (tmp_path / "handover_gym" / "env.py").write_text("def f():\n    from eval.harness import evaluate\n")
    (tmp_path / "baselines" / "rules.py").write_text("import handover_gym.env\nfrom train import agents\n")
    assert layer_violations(tmp_path) == ["handover_gym/env.py imports eval", "baselines/rules.py imports train"]
