"""The layers of docs/architecture.md, enforced: import-linter's contracts in pyproject.toml hold for the
package, every module of rtcn sits in one of their layers, and README's layout table and
docs/architecture.md's table list exactly those layers, bottom first, in the contracts' order."""

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PYPROJECT = REPO / "pyproject.toml"
CONTRACTS = tomllib.loads(PYPROJECT.read_text())["tool"]["importlinter"]["contracts"]
(LAYERS,) = [contract["layers"] for contract in CONTRACTS if contract["type"] == "layers"]


def layer_modules(layer: str) -> list[str]:
    """The modules of one layer entry (siblings joined by `|` or `:`)."""
    return [name.strip() for name in re.split(r"[|:]", layer)]


def layer_of(module: str) -> int:
    """Index in LAYERS (0 = top) of the layer holding the dotted `module`."""
    found = [
        i for i, layer in enumerate(LAYERS) for m in layer_modules(layer) if module == m or module.startswith(f"{m}.")
    ]
    assert len(found) == 1, f"{module} is in layers {found} of pyproject.toml's contract"
    return found[0]


def test_import_contracts_hold():
    # In a process of its own: import-linter reconfigures logging, which silenced the log records later
    # tests (test_quiet_output) read.
    lint = Path(sys.executable).with_name("lint-imports")
    run = subprocess.run(
        [str(lint), "--config", str(PYPROJECT), "--no-cache"], capture_output=True, text=True, cwd=REPO
    )
    assert run.returncode == 0, run.stdout + run.stderr


def test_every_module_of_rtcn_is_in_a_layer():
    package = REPO / "rtcn"
    top_level = [p for p in package.iterdir() if p.name != "__init__.py" and p.name != "__pycache__"]
    names = [f"rtcn.{p.stem}" for p in top_level if p.suffix == ".py" or p.is_dir()]
    for name in names:
        layer_of(name)
    assert len(names) == sum(len(layer_modules(layer)) for layer in LAYERS)  # and no layer names a stranger


def _table_modules(doc: Path, header: str, column: int) -> list[list[str]]:
    """For each row of `doc`'s table with `header` that names rtcn code, the dotted modules of its `column`:
    code spans after the first are relative to the first one's folder (`rtcn/data/features.py`, `index.py`)."""
    text = doc.read_text()
    table = text[text.index(header) :].split("\n\n", 1)[0].splitlines()[2:]
    rows = []
    for line in table:
        spans = re.findall(r"`([^`]+)`", line.strip("|").split("|")[column])
        if not spans or not spans[0].startswith("rtcn/"):
            continue
        base = spans[0] if spans[0].endswith("/") else spans[0].rsplit("/", 1)[0] + "/"
        paths = [spans[0], *(base + span for span in spans[1:])]
        rows.append([path.removesuffix("/").removesuffix(".py").replace("/", ".") for path in paths])
    return rows


@pytest.mark.parametrize(
    ("doc", "header", "column"),
    [("README.md", "| path | what lives there |", 0), ("docs/architecture.md", "| layer | modules | owns |", 1)],
)
def test_docs_list_the_contract_layers_bottom_first(doc, header, column):
    rows = _table_modules(REPO / doc, header, column)
    by_row = [{layer_of(module) for module in modules} for modules in rows]
    assert by_row == [{i} for i in reversed(range(len(LAYERS)))], list(zip(rows, by_row, strict=True))
