"""Build SUMO networks from the catalogue's plain-XML sources, cached by content hash.

The ``netconvert`` binary comes with the ``eclipse-sumo`` wheel (``sumo.SUMO_HOME/bin``);
nothing outside pip is needed. Built networks go to ``$HFBENCH_CACHE/networks/`` or
``~/.cache/hfbench/networks/``, one folder per hash of the sources and options, so a
changed source gets a fresh build and an unchanged one is never rebuilt.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from pathlib import Path

from hfbench.scenarios.common.errors import InvalidNetwork, ScenarioNotFound

CATALOGUE_DIR = Path(__file__).resolve().parents[1] / "catalogue"

# Why each option: 4 decimals keep curvature computed from lane shapes accurate (the
# default 2 decimals put ~10 % noise on a 25 m radius sampled at 0.5 m); a finer
# internal-link detail keeps the turning curves inside junctions smooth; turnarounds
# are no lane-keeping manoeuvre.
NETCONVERT_OPTIONS = (
    "--precision",
    "4",
    "--junctions.internal-link-detail",
    "20",
    "--no-turnarounds",
    "true",
    "--no-warnings",
    "true",
)
_BUILD_TIMEOUT = 120.0  # [s]


def sumo_binary(name: str) -> Path:
    """Path of a SUMO binary (``netconvert``, ``netgenerate``, ``sumo``) from the wheel."""
    import sumo

    path = Path(sumo.SUMO_HOME) / "bin" / name
    if not path.exists():
        raise FileNotFoundError(f"{name} not found under {path.parent} (eclipse-sumo wheel)")
    return path


def cache_dir() -> Path:
    """Root of built networks: ``$HFBENCH_CACHE/networks`` or ``~/.cache/hfbench/networks``."""
    root = os.environ.get("HFBENCH_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "hfbench"
    return base / "networks"


def scenario_dir(name: str) -> Path:
    """Source folder of catalogue scenario ``name``.

    Raises:
        ScenarioNotFound: No such folder in the catalogue.
    """
    path = CATALOGUE_DIR / name
    if not (path / "spec.toml").is_file():
        known = ", ".join(catalogue_scenarios())
        raise ScenarioNotFound(f"unknown driving scenario {name!r} (known: {known})")
    return path


# Listing order: from the plain loop to the hardest roads; folders not named here follow, sorted.
CATALOGUE_ORDER = ("curvy_loop", "s_bends", "hairpin", "highway_traffic", "urban_grid")


def catalogue_scenarios() -> list[str]:
    """Names of the catalogue's driving scenarios in listing order."""
    found = {p.parent.name for p in CATALOGUE_DIR.glob("*/spec.toml")}
    return [n for n in CATALOGUE_ORDER if n in found] + sorted(found - set(CATALOGUE_ORDER))


def source_hash(node_file: Path, edge_file: Path) -> str:
    """Hex digest over the sources, the netconvert options and the SUMO version."""
    import sumo

    digest = hashlib.sha256()
    for path in (node_file, edge_file):
        digest.update(path.read_bytes())
    digest.update(" ".join(NETCONVERT_OPTIONS).encode())
    digest.update(getattr(sumo, "__version__", "").encode())
    return digest.hexdigest()[:16]


def network_digest(path: str | Path) -> str:
    """SHA-256 (hex) of a network file's content: a user network's identity in run ids."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def build_network(node_file: Path, edge_file: Path, name: str | None = None) -> Path:
    """Build (or take from the cache) the ``.net.xml`` of a pair of plain-XML sources.

    Args:
        node_file: ``.nod.xml`` path.
        edge_file: ``.edg.xml`` path.
        name: File stem of the network; defaults to the node file's stem.

    Returns:
        Path of the built ``.net.xml`` in the cache.

    Raises:
        InvalidNetwork: netconvert failed; the message names the file and its first error.
    """
    stem = name or node_file.name.removesuffix(".nod.xml")
    target = cache_dir() / source_hash(node_file, edge_file) / f"{stem}.net.xml"
    if target.is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    # Build into a temporary file and rename: a concurrent or killed build never leaves
    # a half-written network that later looks complete.
    fd, tmp = tempfile.mkstemp(suffix=".net.xml", dir=target.parent)
    os.close(fd)
    cmd = [
        str(sumo_binary("netconvert")),
        "--node-files",
        str(node_file),
        "--edge-files",
        str(edge_file),
        "--output-file",
        tmp,
        *NETCONVERT_OPTIONS,
    ]
    try:
        import sumo

        env = {**os.environ, "SUMO_HOME": sumo.SUMO_HOME}  # silences netconvert's warning
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=_BUILD_TIMEOUT, env=env)
        if proc.returncode != 0:
            errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("Error")]
            first = errors[0] if errors else (proc.stderr.strip().splitlines() or ["?"])[0]
            raise InvalidNetwork(f"netconvert failed on {edge_file}: {first}")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


def scenario_network(name: str) -> Path:
    """The built ``.net.xml`` of catalogue scenario ``name`` (built on first use)."""
    src = scenario_dir(name)
    return build_network(src / f"{name}.nod.xml", src / f"{name}.edg.xml", name)
