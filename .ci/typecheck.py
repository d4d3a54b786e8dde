"""Type-check the package with mypy under its import names: `python .ci/typecheck.py`.

pyproject.toml maps import names onto folders (`hfbench` is `benchmark/`, `hfbench.scenarios`
is `scenarios/`, ...), and the editable install finds them through an import hook that mypy
does not run. This script lays the folders out as `import hfbench` sees them, as symbolic links
under `build/typecheck/` (the `mypy_path` of `[tool.mypy]`), runs `mypy -p hfbench` with the
settings of `[tool.mypy]`, and prints mypy's report with each path turned back into the
repository's own. Its exit status is mypy's.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
import tomllib
from pathlib import Path

from mypy import api

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / "build" / "typecheck"
PATH_AT_START = re.compile(r"^(?P<path>[^:\s]+\.pyi?)(?P<rest>:.*)$")


def package_dirs() -> dict[str, Path]:
    """The folder of each import name, from `[tool.setuptools] package-dir`."""
    with (ROOT / "pyproject.toml").open("rb") as file:
        config = tomllib.load(file)
    mapping = config["tool"]["setuptools"]["package-dir"]
    return {name: ROOT / folder for name, folder in mapping.items()}


def build_tree(dirs: dict[str, Path]) -> None:
    """Link every entry of each mapped folder into `TREE` at the place its import name names."""
    shutil.rmtree(TREE, ignore_errors=True)
    for name in sorted(dirs):  # a package before the packages mapped inside it
        place = TREE.joinpath(*name.split("."))
        if place.is_symlink():
            raise SystemExit(f"{name} is mapped to {dirs[name]} and also lies inside its parent")
        place.mkdir(parents=True, exist_ok=True)
        for entry in sorted(dirs[name].iterdir()):
            if entry.name != "__pycache__":
                (place / entry.name).symlink_to(entry)


def to_source(line: str) -> str:
    """`line` with a leading path into `TREE` replaced by the real file's, relative to the root."""
    match = PATH_AT_START.match(line)
    if match is None:
        return line
    real = Path(os.path.realpath(ROOT / match["path"]))
    if not real.is_relative_to(ROOT):
        return line
    return f"{real.relative_to(ROOT)}{match['rest']}"


def main() -> int:
    """Build the tree, run mypy on `hfbench` from the root and print its report."""
    build_tree(package_dirs())
    os.chdir(ROOT)
    stdout, stderr, status = api.run(["--config-file", "pyproject.toml", "-p", "hfbench"])
    for line in stdout.splitlines():
        print(to_source(line))
    sys.stderr.write(stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
