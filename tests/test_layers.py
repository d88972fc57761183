"""The layering, enforced: which package may import which (the import-linter contracts
in pyproject.toml, read from the source), and what importing a module loads."""
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parent.parent


def test_every_import_contract_is_kept():
    """pyproject.toml's [tool.importlinter] contracts: diagnostics on datagen, never the
    reverse; inside datagen the CLI on the workflows on the config and records layer
    on the physics on the DSP; the diagnostics' methods below the evaluation."""
    linter = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    assert linter, "import-linter is a dev dependency (pip install -e '.[dev]')"
    proc = subprocess.run([linter, "--no-cache"], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-1000:]
    assert "0 broken" in proc.stdout


def test_a_broken_contract_is_reported(tmp_path):
    """The check can fail: a contract that the code breaks is found."""
    config = tmp_path / "contracts.toml"
    config.write_text('[tool.importlinter]\nroot_packages = ["datagen"]\n'
                      '[[tool.importlinter.contracts]]\nname = "upside down"\n'
                      'type = "layers"\nlayers = ["datagen.physics", "datagen.cli"]\n')
    linter = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    proc = subprocess.run([linter, "--no-cache", str(config)], capture_output=True, text=True,
                          cwd=REPO)
    assert proc.returncode != 0 and "datagen.cli" in proc.stdout


@pytest.mark.parametrize("module, absent", [
    ("datagen.dataset", ("numba", "torch")),
    ("datagen.dsp", ("numba", "torch")),
    ("datagen.config", ("numba", "torch")),
    ("diagnostics", ("numba", "torch")),
    ("diagnostics.evaluation.metrics", ("numba", "torch")),
    ("diagnostics.representations.windows", ("numba", "torch")),
    ("diagnostics.cli", ("numba", "torch")),
])
def test_importing_a_module_loads_only_what_it_uses(module, absent):
    code = f"import sys, {module}; print(' '.join(m for m in {absent!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=REPO).stdout.strip()
    assert out == "", f"import {module} loads {out}"
