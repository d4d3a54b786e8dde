"""The suite depends on exactly what it uses: no two distributions that write one import
package (``cv2``: opencv-python and opencv-python-headless; ``pygame``: pygame and
pygame-ce), neither through a dependency's extras nor through an optional extra."""

from __future__ import annotations

import tomllib
from importlib import metadata
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parent.parent
# Distributions that install the same import package: at most one of each group.
CLASHES = (
    {"opencv-python", "opencv-python-headless", "opencv-contrib-python"},
    {"pygame", "pygame-ce"},
)
# highway-env (the third track) up to 1.11 depends on pygame, from 1.12 on pygame-ce.
HIGHWAY_ENV_ON_PYGAME = ("1.10.1", "1.11")


def _project() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def _expanded(requirements: list[str]) -> set[str]:
    """The requirements' names and, for installed ones, what their extras pull in (one
    level: the extras' own requirements)."""
    names = set()
    for text in requirements:
        requirement = Requirement(text)
        names.add(canonicalize_name(requirement.name))
        if not requirement.extras:
            continue
        for extra in requirement.extras:
            for sub in metadata.requires(requirement.name) or []:
                inner = Requirement(sub)
                if inner.marker is not None and inner.marker.evaluate({"extra": extra}):
                    names.add(canonicalize_name(inner.name))
    return names


def test_no_two_distributions_of_one_import_package_in_the_dependencies() -> None:
    project = _project()
    for extra, requirements in {"": [], **project["optional-dependencies"]}.items():
        names = _expanded([*project["dependencies"], *requirements])
        for clash in CLASHES:
            assert len(names & clash) <= 1, f"[{extra or 'base'}] installs {names & clash}"


def test_the_dependencies_take_a_highway_env_on_pygame_ce() -> None:
    (highway,) = [
        Requirement(r)
        for r in _project()["dependencies"]
        if canonicalize_name(Requirement(r).name) == "highway-env"
    ]
    assert not any(highway.specifier.contains(Version(v)) for v in HIGHWAY_ENV_ON_PYGAME)
    assert "pygame-ce" in _expanded(_project()["dependencies"])


def test_the_environment_has_one_distribution_of_each_import_package() -> None:
    installed = {canonicalize_name(d.metadata["Name"]) for d in metadata.distributions()}
    for clash in CLASHES:
        assert len(installed & clash) <= 1, f"installed together: {installed & clash}"
