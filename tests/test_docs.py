"""The documentation kept true: every file it cites exists, the tour and the architecture
name only modules, classes and functions the code defines, every relative link resolves,
the architecture's layer tables are the architecture test's, and the README stays a front
page whose headline figure is the committed leaderboard's."""

from __future__ import annotations

import ast
import json
import re
import unicodedata
from functools import cache
from pathlib import Path

import pytest

from tests.test_architecture import FORBIDDEN, MODULES, PACKAGES, SUBLAYERS

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"
PAGES = [README, *sorted(DOCS.glob("*.md")), ROOT / "results" / "README.md"]
# Pages whose every code name (``module.Name``, ``Class.method()``, ``function()``) is checked.
NAMED = [DOCS / "tour.md", DOCS / "architecture.md"]
README_MAX_BYTES = 20_000
# Where a cited path may start: the repository's folders and top-level files.
PATH_ROOTS = {p.name for p in ROOT.iterdir() if not p.name.startswith(".")} | {".ci"}
# A cited path holding one of these is a pattern, not a file (DIR/runs/<run>.json).
PLACEHOLDERS = ("<", ">", "*", "DIR", "~", "$", "{", "...", "…")
# What commands write, git-ignored (.gitignore): a path there is an output, not a citation.
OUTPUTS = re.compile(r"(results/(runs/[^/]+|policies|checkpoints)|site)/")
FILE_SUFFIXES = (
    ".csv",
    ".html",
    ".json",
    ".md",
    ".mp4",
    ".npz",
    ".osm",
    ".parquet",
    ".png",
    ".pt",
    ".py",
    ".svg",
    ".toml",
    ".txt",
    ".xml",
    ".yml",
    ".zip",
)
# Roots of code names that belong to other libraries (or to variables), not to hfbench.
EXTERNAL = {
    "gym",
    "gymnasium",
    "libsumo",
    "np",
    "numpy",
    "stable_baselines3",
    "torch",
}
NAME = re.compile(r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _prose(text: str) -> str:
    """``text`` without its fenced code blocks."""
    return re.sub(r"^(```|~~~).*?^\1[^\n]*$", "", text, flags=re.S | re.M)


def _spans(text: str) -> list[str]:
    """Inline code spans of the prose."""
    return re.findall(r"`([^`\n]+)`", _prose(text))


def _relative(page: Path) -> str:
    return page.relative_to(ROOT).as_posix()


# ---------------------------------------------------------------- definitions in a file


@cache
def definitions(path: Path) -> dict[str, set[str]]:
    """Names a file defines: ``""`` maps to its top-level names (classes, functions,
    assignments), each class name to its members (methods, class attributes, NamedTuple and
    dataclass fields, and the ``self.X`` its methods assign)."""
    tree = ast.parse(path.read_text())
    found: dict[str, set[str]] = {"": set()}

    def targets(node: ast.stmt) -> list[str]:
        if isinstance(node, ast.Assign):
            return [t.id for t in node.targets if isinstance(t, ast.Name)]
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            return [node.target.id]
        return []

    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            found[""].add(node.name)
        elif isinstance(node, ast.ClassDef):
            found[""].add(node.name)
            members = found.setdefault(node.name, set())
            for item in node.body:
                if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    members.add(item.name)
                members.update(targets(item))
            for inner in ast.walk(node):
                if (
                    isinstance(inner, ast.Attribute)
                    and isinstance(inner.ctx, ast.Store)
                    and isinstance(inner.value, ast.Name)
                    and inner.value.id == "self"
                ):
                    members.add(inner.attr)
        else:
            found[""].update(targets(node))
    return found


def defines(path: Path, qualname: list[str]) -> bool:
    """Whether ``path`` defines ``Name`` or ``Class.member`` (``qualname`` split at dots)."""
    names = definitions(path)
    if not qualname:
        return True
    if qualname[0] not in names[""]:
        return False
    if len(qualname) == 1:
        return True
    return len(qualname) == 2 and qualname[1] in names.get(qualname[0], set())


def _modules_named(dotted: str) -> list[str]:
    """Modules whose dotted name is, or ends with, ``dotted`` (``batched.trainer``)."""
    return [m for m in MODULES if m == dotted or m.endswith("." + dotted)]


def resolve(reference: str) -> str | None:
    """Why a code name does not exist in hfbench, or None where it does.

    ``hfbench.x.y.Name`` and ``hfbench.x.y:Name`` name a module and what it defines;
    ``y.Name`` a module by the end of its dotted name (it must be unique) and a name in it;
    ``Name.member`` or ``Name`` a top-level name of some module (and a member of it).
    """
    parts = reference.replace(":", ".").removesuffix("()").split(".")
    for k in range(len(parts), 0, -1):  # the longest module prefix first
        candidates = _modules_named(".".join(parts[:k]))
        if len(candidates) > 1 and parts[0] != "hfbench":
            return f"{'.'.join(parts[:k])} names {len(candidates)} modules: {candidates}"
        if len(candidates) == 1:
            path = MODULES[candidates[0]]
            if defines(path, parts[k:]):
                return None
            return f"{_relative(path)} does not define {'.'.join(parts[k:])}"
    if parts[0] == "hfbench":
        return "no such module"
    homes = [path for path in MODULES.values() if parts[0] in definitions(path)[""]]
    if not homes and len(parts) == 1:  # a method named alone: ``observe()``
        members = (m for path in MODULES.values() for m in definitions(path).values())
        if any(parts[0] in names for names in members):
            return None
    if not homes:
        return None if parts[0] in EXTERNAL else "defined nowhere in hfbench"
    if any(defines(path, parts) for path in homes):
        return None
    return f"{', '.join(_relative(p) for p in homes)} define {parts[0]}, not {reference}"


def is_code_name(span: str) -> bool:
    """Whether a code span names code: dotted, a call, CamelCase or an UPPER_CASE constant
    (a lone lowercase word is a value: ``latent``, ``sac``)."""
    bare = span.removesuffix("()")
    if not NAME.fullmatch(bare.replace(":", ".", 1)) or span.endswith(FILE_SUFFIXES):
        return False
    if "." in bare or ":" in bare or span.endswith("()"):
        return True
    camel = bare[0].isupper() and any(c.islower() for c in bare)
    return camel or re.fullmatch(r"[A-Z][A-Z0-9]*(?:_[A-Z0-9]+)+", bare) is not None


def is_path(span: str) -> bool:
    """Whether a code span is a path into the repository (not a pattern of one)."""
    path = span.split("::")[0].rstrip("/")
    first = path.split("/")[0]
    if first not in PATH_ROOTS or any(p in span for p in PLACEHOLDERS) or " " in path:
        return False
    if OUTPUTS.match(span.split("::")[0]):
        return False
    return "/" in path or path.endswith(FILE_SUFFIXES)


def path_problem(span: str) -> str | None:
    """Why a cited ``path`` or ``path.py::Name`` does not exist, or None."""
    path, _, qualname = span.partition("::")
    target = ROOT / path
    if not target.exists():
        return "no such file"
    if qualname and not defines(target, qualname.removesuffix("()").split(".")):
        return f"{path} does not define {qualname}"
    return None


# ---------------------------------------------------------------- tests of the checks


def test_the_name_check_tells_real_names_from_wrong_ones():
    assert resolve("hfbench.training.batched.trainer.BatchTrainer.train_step") is None
    assert resolve("hfbench.encoders.latent:LatentObservation") is None
    assert resolve("sac.BatchedSAC.update()") is None
    assert resolve("BatchTrainer._env_step()") is None
    assert resolve("RunState.expert_steps") is None  # a dataclass field
    assert resolve("BatchTrainer.live") is None  # assigned in __init__
    assert resolve("make_env()") is None
    assert resolve("torch.baddbmm") is None
    assert resolve("BatchTrainer.no_such_method") is not None
    assert resolve("hfbench.training.no_such_module") is not None
    assert resolve("NoSuchClass") is not None
    assert resolve("builders.make_pendulum_env") is not None  # imported there, not defined
    assert resolve("batched.trainer") is None and resolve("hfbench.cli") is None


def test_the_span_classifier():
    assert is_code_name("BatchedSAC.update()") and is_code_name("RunConfig")
    assert is_code_name("OBSERVATION_TYPES") and is_code_name("make_env()")
    assert not is_code_name("latent") and not is_code_name("--trainer batched")
    assert not is_code_name("spec.toml") and not is_code_name("hfbench/CurvyLoop-v2")
    assert is_path("benchmark/training/batched/sac.py") and is_path("tests/test_docs.py")
    assert is_path("scenarios/catalogue/") and is_path("pyproject.toml")
    assert not is_path("DIR/runs/<run>.json") and not is_path("results/runs/*.json")
    assert not is_path("results/runs/curvy_loop/leaderboard.json")  # written by hfbench run
    assert is_path("results/runs/pendulum__sac__seed0__x.json") and not is_path("site/")
    assert path_problem("benchmark/protocol/feedback.py::FeedbackSchedule.expert_acts") is None
    assert path_problem("benchmark/protocol/feedback.py::Nothing") is not None
    assert path_problem("benchmark/no_such_file.py") is not None


# ---------------------------------------------------------------- the pages


def test_the_pages_exist():
    for name in ("tour.md", "architecture.md", "usage.md", "trainers.md", "scenarios.md"):
        assert (DOCS / name).is_file(), name
    assert (DOCS / "human-in-the-loop.md").is_file()
    assert (DOCS / "metrics-and-thresholds.md").is_file()
    assert (ROOT / "results" / "README.md").is_file()


@pytest.mark.parametrize("page", PAGES, ids=_relative)
def test_every_cited_path_exists(page):
    wrong = [
        f"{span}: {problem}"
        for span in _spans(page.read_text())
        if is_path(span) and (problem := path_problem(span))
    ]
    assert wrong == []


@pytest.mark.parametrize("page", NAMED, ids=_relative)
def test_every_code_name_exists(page):
    spans = _spans(page.read_text())
    names = [s for s in spans if is_code_name(s)]
    assert len(names) > 20  # the check sees the page's names
    wrong = [f"{name}: {why}" for name in names if (why := resolve(name))]
    assert wrong == []


def slug(heading: str) -> str:
    """The anchor of a heading, as Python-Markdown's ``toc`` (mkdocs) makes it; GitHub's
    agrees for headings of words, spaces and hyphens."""
    text = re.sub(r"[`*]", "", heading)
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def anchors(page: Path) -> set[str]:
    """The anchors of a Markdown page's headings."""
    headings = re.findall(r"^#{1,6}\s+(.+?)\s*#*$", _prose(page.read_text()), flags=re.M)
    return {slug(h) for h in headings}


def links(page: Path) -> list[str]:
    """Link targets of a page's prose (code spans and blocks left out)."""
    prose = re.sub(r"`[^`\n]+`", "", _prose(page.read_text()))
    return LINK.findall(prose)


@pytest.mark.parametrize("page", PAGES, ids=_relative)
def test_every_relative_link_resolves(page):
    wrong = []
    for target in links(page):
        if re.match(r"[a-z]+:", target):  # https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        if not path:
            file = page
        elif path.startswith("/"):  # GitHub's absolute form: from the repository's root
            file = ROOT / path.lstrip("/")
        else:
            file = (page.parent / path).resolve()
        if not file.exists():
            wrong.append(f"{target}: no such file")
        elif anchor and file.suffix == ".md" and anchor not in anchors(file):
            wrong.append(f"{target}: no heading #{anchor} in {_relative(file)}")
    assert wrong == []


def test_the_link_check_finds_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Top\n\n[a](page.md#top) [b](gone.md) `[c](gone.md)`\n")
    assert links(page) == ["page.md#top", "gone.md"]
    assert anchors(page) == {"top"}
    assert slug("Trainers: `batched` and sb3") == "trainers-batched-and-sb3"


def test_the_readme_is_a_front_page():
    size = README.stat().st_size
    assert size < README_MAX_BYTES, f"README.md is {size} bytes"
    assert len(README.read_text().splitlines()) <= 260


def test_the_readme_gives_the_ci_commands():
    text = README.read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    for command in ('pip install torch==2.13.0 -e ".[test]"', "python -m pytest -q"):
        assert command in text
        assert command.replace("pip install", "pip install -q") in ci or command in ci
    assert "hfbench run --scenario curvy_loop --preset quick" in text


def test_the_headline_figure_is_the_leaderboards():
    board = json.loads((ROOT / "results" / "leaderboard.json").read_text())
    gains = [
        e["improvement_pct"]
        for e in board["entries"]
        if (e["scenario"], e["obs"], e["episodes"]) == ("curvy_loop", "latent", 90)
        and e["vehicle"] == "kinematic"  # the headline's sweep, until its republish is whole
        and e["improvement_pct"] is not None
    ]
    assert len(gains) == 4
    headline = f"+{min(gains):.1f} % to +{max(gains):.1f} %"
    assert headline in README.read_text()
    assert headline in (ROOT / "results" / "README.md").read_text()


# ---------------------------------------------------------------- the architecture's tables


def _block_after(text: str, heading: str) -> str:
    """The first fenced code block after ``heading``."""
    after = text.split(heading, 1)[1]
    return re.search(r"```[^\n]*\n(.*?)```", after, flags=re.S).group(1)


def test_the_architecture_draws_the_tests_sub_layers():
    text = (DOCS / "architecture.md").read_text()
    drawn = {}
    for line in _block_after(text, "## Sub-packages").splitlines():
        if ":" not in line:
            continue
        layer, order = line.split(":", 1)
        ranks = [tuple(g.strip() for g in rank.split("=")) for rank in order.split("→")]
        drawn[layer.strip()] = ranks
    assert drawn == {layer: [tuple(r) for r in ranks] for layer, ranks in SUBLAYERS.items()}


def test_the_architecture_draws_the_tests_layers():
    text = (DOCS / "architecture.md").read_text()
    rows = [line.split("|")[1:-1] for line in text.splitlines() if line.startswith("| ")]
    drawn = {}
    for cells in rows:
        name = re.fullmatch(r"\s*`([\w.]+)`\s*", cells[1]) if len(cells) > 3 else None
        if name and name.group(1) in PACKAGES:
            drawn[name.group(1)] = set(re.findall(r"`([\w.]+)`", cells[3]))
    allowed = {layer: set(PACKAGES) - {layer} - set(FORBIDDEN.get(layer, ())) for layer in PACKAGES}
    assert drawn == allowed
