"""Nothing stale in the docs: every quoted figure is in the output it cites, every output is newer
than the code that makes it, every named path and module exists.

Run ``python scripts/check_docs.py`` (``tests/test_docs.py`` runs it in ``make test``); it prints
one line per problem, ``DOC:LINE: ...`` naming the figure and the files it looked in, and exits 1
when there is one.

What it checks, in README.md, docs/*.md, baselines/README.md, baselines/init/README.md and
results/*/README.md (the *docs*):

1. **Figures against their outputs.** A doc is cut into blocks: paragraphs, list items and table
   rows (fenced and indented code are not blocks). A block *cites* an output when it names an
   existing file or folder under ``results/`` or ``reports/`` (or a ``baselines/checkpoints/*.json``
   record), as a link, a path or a file name beside the doc; a cited ``NAME.toml`` brings its
   ``NAME_*`` outputs (a run's config and its evaluation history). A table row also cites what the
   paragraph just above its table cites. In a citing block every figure must occur in one of the
   cited files (a folder: every text file in it). A figure is a number outside inline code, link
   targets, paths, file names and words (``159bce6``, ``team_ppo_stage2``) that has a decimal
   point, a thousands separator or a unit (%, ×, x, k, M, s, ms, µs, min, mm, m, °, KB, MB, GB,
   points, ... steps/s, episodes/s), or is an integer of 10 or more. Not figures: integers below 10,
   signed integers and e-notation without a unit (settings: penalty -30, learning rate 3e-5),
   dates, version numbers, and numbers after a label word ("seeds 0-99", "n = 6", "issue 13",
   "eq. (12)", "step 06", "batch 128", ranges continuing them).
   Matching allows the formatting that docs use: rounding to the digits shown (``8.25 s`` matches
   ``8.2540``), a percentage against a fraction (``98 %`` matches ``0.98``), ``15 k`` against
   ``14,565`` and ``900k`` steps against 900,720 (k and M within 0.1 %), ``18.7 min`` against
   1124 s, thousands separators, ``×``/``x`` suffixes, and signs (``−0.6`` matches ``-0.6``).
   A figure is found when its value occurs anywhere in a cited file, so citing a large file (a
   folder, a ``results.json`` with every episode) makes the check weak: cite the file the figure
   is read from.

   A block that quotes figures with units or decimals and names a command that measures
   (``benchmarks/...``, ``scripts/bad_inputs.py``, ``siege-mj perf|bench|gap|eval|calibrate|sweep``)
   but cites no output is an error too: the figure has no committed source. Blocks that cite
   nothing and name no such command are not checked.

   Markers, as HTML comments (invisible on the rendered page), each with a reason after the colon
   and every quoted figure before it:

   - ``<!-- check-docs source PATH [PATH ...]: reason -->`` adds cited outputs to its block;
   - ``<!-- check-docs allow "0.24 m" "1.55×": reason -->``: figures of the block that are not in
     the cited files (settings, dimensions, labels, ratios derived from them; the reason says);
   - ``<!-- check-docs count "526": reason -->``: integers below 10 or others that would be
     skipped but *are* measurements (a number of cases), checked like figures;
   - ``<!-- check-docs unverified: reason -->``: the block's figures have no committed output
     (the reason says where they came from); nothing in the block is checked;
   - ``<!-- check-docs gone "PATH": reason -->``: a path the doc names as history (a removed
     file); it holds for the whole doc and is an error once the path exists again.

   A marker on a line of its own applies to the next block, and before a table to all its rows;
   one inside a paragraph or row to that block (and a paragraph's to the table under it). A
   marker's figures that neither its block nor the rows under it quote are an error, so markers do
   not outlive their text.

2. **Outputs older than the code that makes them.** ``scripts/check_docs.toml`` declares, for each
   committed output, the files that produce it (the script or module that measures, the shipped
   weights it evaluates). From git it takes the output's last commit and lists the commits after
   it that touched a producer; each is an error unless listed in the entry's ``unchanged_by``
   (with the reason that output did not change: a docstring, a refactor with the same output).
   What it can tell: that a producer changed after its output was committed. What it cannot:
   whether that change moves a number (hence ``unchanged_by``), changes in code the producer
   calls but that is not declared (the library under a benchmark changes too often to declare
   all of it), uncommitted changes (only commits count), and outputs not declared. Without git
   (an unpacked sdist) this part is skipped with a note.

3. **Named paths and modules exist.** Every ``siege_mj/``, ``benchmarks/``, ``scripts/``,
   ``results/``, ``reports/``, ``baselines/``, ``docs/``, ``tests/``, ``examples/`` and ``assets/``
   path (placeholders such as ``<algo>``, ``NAME``, ``seedS`` and ``*`` as globs; ``file.py::name``
   also checks the name), relative ``pkg/module.py`` paths (under the doc's folder, the root or
   ``siege_mj/``), relative links, and dotted ``siege_mj.a.b.C`` names (a module file or package,
   then names defined in it; the wheel's data packages from pyproject's ``package-dir``); and, in
   the layout block of README.md (lines ``siege_mj/PKG/  text``), every single lower-case word of
   the text outside parentheses, split at commas, colons, semicolons and " and ", must be a module
   or subpackage of PKG (so name modules there, and describe them in parentheses); a bare
   ``name.py`` anywhere must be the name of some Python file of the repository.
"""

from __future__ import annotations

import argparse
import bisect
import dataclasses
import glob
import re
import subprocess
import sys
import tomllib
from collections.abc import Iterable, Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONFIG = "scripts/check_docs.toml"
DOC_GLOBS = (
    "README.md",
    "docs/*.md",
    "baselines/README.md",
    "baselines/init/README.md",
    "results/*/README.md",
)
ROOTS = (
    "siege_mj",
    "benchmarks",
    "scripts",
    "results",
    "reports",
    "baselines",
    "docs",
    "tests",
    "examples",
    "assets",
)
SOURCE_ROOTS = ("results/", "reports/")
BINARY_SUFFIXES = {".png", ".mp4", ".pt", ".zip", ".pkl", ".gif", ".jpg", ".svg"}
MAX_SOURCE_BYTES = 4_000_000

MINUS = "−-"
NUMBER = re.compile(
    r"(?<![\w.,/])([+"
    + MINUS
    + r"]?)(\d{1,3}(?:,\d{3})+(?:\.\d+)?|\d+(?:\.\d+)?(?:e[+"
    + MINUS
    + r"]?\d+)?)(?![\w.]*[/\\])"
)
UNIT = re.compile(
    r"[ \u00a0\u2009\u202f]?(%|×|x(?![a-zA-Z])|k(?![a-zA-Z])|M(?![a-zA-Z])|µs|ms|min(?![a-z])"
    r"|mm|s(?![a-zA-Z])|m(?![a-zA-Z])|°|KB|MB|GB|points?(?![a-z])"
    r"|(?:[\w-]+ )?[\w-]*(?:steps?|episodes?)/s)"
)
SCALE = {"k": 1e3, "M": 1e6}
RANGE_END = re.compile(r"[-–]\d+(?:\.\d+)?\s?(k|M)(?![a-zA-Z])")
# a number right after these words is a label, not a figure
LABEL_BEFORE = re.compile(
    r"(?:\beqs?\.|\bTable|\bFig\.|\bissues?|\bsections?|\bsteps?|\bseeds?|\bn|\bW|\bstage|"
    r"\btrials?|\blines?|\bversion|\bv|\bpython|\bPython|#|==|≥|>=|\bseed\(s\)|\bn_envs|\bk|"
    r"\b[Bb]atch|\bstd|\bcommit|\bplot|\bshrink|\bband|\bfrom seed|\bseeds from|\bworld|\bpursuers?)\s*[=≤≥<>]?\s*\(?$"
)
DIRECTIVE = re.compile(r"<!--\s*check-docs\s+(source|allow|count|unverified|gone)\b(.*?)-->", re.S)
COMMENT = re.compile(r"<!--.*?-->", re.S)
CODE_SPAN = re.compile(r"`[^`]*`")
LINK = re.compile(r"\[([^\]]*)\]\(([^)\s]+)\)")
PATH = re.compile(
    r"(?<![\w/.~$-])((?:" + "|".join(ROOTS) + r")/(?:\{[^}\s]*\}|[\w./<>*\-])*(?:::\w+)?)"
)
GYM_ID = re.compile(r"siege_mj/[A-Z]\w*-v\d+")
BARE_FILE = re.compile(r"(?<![\w/.-])([\w.-]+(?:/[\w.-]+)*\.(?:txt|json|md|csv|toml))\b")
RELATIVE_PY = re.compile(r"(?<![\w/.~$-])([a-z_0-9]+/[\w/]*\w\.py)(?:::(\w+))?\b")
MODULE = re.compile(r"(?<![\w/.])(siege_mj(?:\.\w+)+)(?![\w/])")  # not siege_mj.policy/2
MEASURING = re.compile(
    r"benchmarks/\w+\.(?:py|sh)|scripts/bad_inputs\.py|siege-mj (?:perf|bench|gap|eval|calibrate"
    r"|sweep)\b"
)
BARE_PY = re.compile(r"(?<![\w/.~$-])([A-Za-z_]\w*\.py)\b")
LAYOUT_LINE = re.compile(r"^siege_mj/(\w+)/\s{2,}(.*)$")


@dataclasses.dataclass(frozen=True)
class Problem:
    doc: str
    line: int
    message: str

    def __str__(self) -> str:
        return f"{self.doc}:{self.line}: {self.message}"


@dataclasses.dataclass
class Block:
    doc: str
    line: int  # first line, 1-based
    text: str
    kind: str  # "paragraph", "item", "row", "comment"
    sources: list[str] = dataclasses.field(default_factory=list)
    allow: list[str] = dataclasses.field(default_factory=list)
    counts: list[str] = dataclasses.field(default_factory=list)
    gone: list[str] = dataclasses.field(default_factory=list)
    unverified: bool = False
    parents: list[Block] = dataclasses.field(default_factory=list)  # a row's paragraph, table


@dataclasses.dataclass(frozen=True)
class Figure:
    text: str  # as written, e.g. "98 %"
    value: float  # absolute value, unscaled
    decimals: int
    unit: str
    line_offset: int
    bare: bool = False  # an integer with no unit


# ---------------------------------------------------------------------------------------------
# Reading docs


def doc_paths(root: Path) -> list[str]:
    found: list[str] = []
    for pattern in DOC_GLOBS:
        found += sorted(str(p.relative_to(root)) for p in root.glob(pattern) if p.is_file())
    return found


def blocks_of(doc: str, text: str) -> tuple[list[Block], list[tuple[int, str]]]:
    """The doc's blocks and its fenced-code lines (line number, text)."""
    blocks: list[Block] = []
    code: list[tuple[int, str]] = []
    current: list[str] = []
    start = 0
    kind = "paragraph"
    in_fence = False

    def flush() -> None:
        nonlocal current
        if current:
            joined = "\n".join(current)
            k = "comment" if COMMENT.sub("", joined).strip() == "" else kind
            blocks.append(Block(doc, start, joined, k))
        current = []

    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if stripped.startswith("```"):
            flush()
            in_fence = not in_fence
            continue
        if in_fence:
            code.append((number, line))
            continue
        if not stripped or stripped.startswith("#"):
            flush()
            if stripped.startswith("#"):
                blocks.append(Block(doc, number, stripped, "heading"))
            continue
        if stripped.startswith("|"):
            flush()
            if re.fullmatch(r"\|[\s:|-]+\|", stripped):
                continue
            blocks.append(Block(doc, number, stripped, "row"))
            continue
        if line.startswith("    ") and not current and (not blocks or blocks[-1].kind != "item"):
            code.append((number, line))  # an indented code block
            continue
        if re.match(r"^\s{0,3}(?:[-*]|\d+\.)\s", line):
            flush()
            start, kind = number, "item"
            current = [line]
            continue
        if not current:
            start, kind = number, "paragraph"
        current.append(line)
    flush()
    return blocks, code


def apply_directives(blocks: list[Block], problems: list[Problem]) -> list[Block]:
    """Directives into their blocks; table rows inherit the paragraph above their table and the
    markers on lines of their own just before it."""
    pending: list[tuple[str, str, int]] = []
    parents: list[Block] = []  # of the current table's rows
    previous: Block | None = None
    out: list[Block] = []
    for block in blocks:
        found = [(m.group(1), m.group(2), block.line) for m in DIRECTIVE.finditer(block.text)]
        if block.kind == "comment":
            pending += found
            continue
        if block.kind == "heading":
            pending, parents, previous = [], [], block
            continue
        target = block
        if block.kind == "row" and (previous is None or previous.kind != "row"):
            parents = [previous] if previous is not None and previous.kind != "heading" else []
            if pending:  # markers on their own lines before a table: the whole table's
                target = Block(block.doc, pending[0][2], "", "table")
                parents.append(target)
        for directive, body, line in pending:
            _apply(target, directive, body, line, problems)
        for directive, body, line in found:
            _apply(block, directive, body, line, problems)
        pending = []
        if block.kind == "row":
            block.parents = list(parents)
        previous = block
        out.append(block)
    return out


def _apply(block: Block, directive: str, body: str, line: int, problems: list[Problem]) -> None:
    head, _, reason = body.partition(":")
    if not reason.strip() and directive != "unverified":
        problems.append(
            Problem(block.doc, line, f"check-docs {directive}: give a reason after ':'")
        )
    if directive == "unverified":
        if not body.strip(": \n"):
            problems.append(Problem(block.doc, line, "check-docs unverified: give a reason"))
        block.unverified = True
    elif directive == "source":
        block.sources += head.split()
    elif directive == "allow":
        block.allow += re.findall(r'"([^"]+)"', head)
    elif directive == "count":
        block.counts += re.findall(r'"([^"]+)"', head)
    elif directive == "gone":
        block.gone += re.findall(r'"([^"]+)"', head)


# ---------------------------------------------------------------------------------------------
# Figures


def prose(text: str) -> str:
    """What a reader reads as prose: no comments, code spans, link targets or paths (lengths kept,
    so that offsets still map to lines)."""

    def blank(match: re.Match[str]) -> str:
        return re.sub(r"[^\n]", " ", match.group(0))

    text = COMMENT.sub(blank, text)
    text = CODE_SPAN.sub(blank, text)
    text = LINK.sub(lambda m: "[" + m.group(1) + "]" + " " * (len(m.group(2)) + 2), text)
    text = PATH.sub(blank, text)
    text = re.sub(r"\b[\w.-]+\.(?:py|toml|json|txt|md|csv|pt|zip|xml|sh)\b", blank, text)
    text = re.sub(r"\b\d{4}-\d{2}-\d{2}\b", blank, text)  # dates
    return text


def figures(text: str, counts: Iterable[str] = ()) -> list[Figure]:
    """The figures of a block's prose (see the module docstring); ``counts`` adds bare integers."""
    wanted_counts = {c.replace(",", "") for c in counts}
    found: list[Figure] = []
    plain = prose(text)
    last_label_end = -10
    for match in NUMBER.finditer(plain):
        sign, digits = match.group(1), match.group(2)
        before = plain[max(0, match.start() - 24) : match.start()]
        unit_match = UNIT.match(plain, match.end())
        unit = unit_match.group(1) if unit_match else ""
        ranged = RANGE_END.match(plain, match.end())
        if not unit and ranged:  # "1.8-2.7M": the range's unit
            unit = ranged.group(1)
        end = unit_match.end() if unit_match else match.end()
        if re.match(r"\w", plain[end : end + 1]):
            continue  # part of a word: a commit hash (159bce6), a name (team_ppo_stage2)
        written = (sign + digits + plain[match.end() : end]).strip()
        is_count = digits.replace(",", "") in wanted_counts
        # a range continues a label: "seeds 0-99", "n = 3..6", "steps 10, 11, 12"
        joined_to_label = match.start() - last_label_end <= 3 and re.fullmatch(
            r"[\s–\-.,/and]*", plain[last_label_end : match.start()] or " "
        )
        if not is_count and (
            (LABEL_BEFORE.search(before) and unit not in ("%", "×", "x"))
            or (joined_to_label and not unit)
            or (re.search(r"\(\s*$", before) and re.match(r"\)", plain[match.end() :]))
        ):
            last_label_end = match.end()
            continue
        mantissa, _, exponent = digits.replace("−", "-").partition("e")
        decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
        decimals -= int(exponent or 0)  # 3.5e-10: the last digit shown is 1e-11
        bare_integer = "." not in digits and "," not in digits and not unit
        if bare_integer and not is_count and ("e" in digits or int(digits) < 10 or sign):
            continue  # small counts (n = 3), settings (penalty -30, learning rate 3e-5)
        if re.match(r"\d+\.\d+\.\d+", plain[match.start() :]):  # a version number
            continue
        value = abs(float(digits.replace(",", "").replace("−", "-")))
        line_offset = text.count("\n", 0, match.start())
        found.append(Figure(written, value, decimals, unit, line_offset, bare_integer))
    return found


class Source:
    """The numbers of one output file, sorted, for matching within a rounding tolerance."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            text = path.read_text(errors="replace")[:MAX_SOURCE_BYTES]
        except OSError:
            text = ""
        values = []
        for match in re.finditer(
            r"\d{1,3}(?:,\d{3})+(?:\.\d+)?|\d+(?:\.\d+)?(?:[eE][+-]?\d+)?", text
        ):
            try:
                values.append(abs(float(match.group(0).replace(",", ""))))
            except ValueError:
                continue
        self.values = sorted(values)

    def has(self, low: float, high: float) -> bool:
        i = bisect.bisect_left(self.values, low)
        return i < len(self.values) and self.values[i] <= high


def candidates(figure: Figure) -> Iterator[tuple[float, float]]:
    """(low, high) windows of source values that the figure, as written, may stand for."""
    half = 0.5 * 10 ** (-figure.decimals) * (1 + 1e-9) + 1e-12
    scale = SCALE.get(figure.unit, 1.0)
    yield (figure.value - half) * scale, (figure.value + half) * scale
    if figure.unit in SCALE:  # step counts: "900k" for 900,720 (within 0.1 %)
        yield figure.value * scale * 0.999, figure.value * scale * 1.001
    if figure.unit in ("%", "points", "point") or not figure.unit:
        yield (figure.value - half) / 100, (figure.value + half) / 100
    if figure.unit == "" and figure.value <= 1:
        yield (figure.value - half) * 100, (figure.value + half) * 100
    if figure.unit == "min":  # "18.7 min" for a wall time of 1124 s
        yield (figure.value - half) * 60, (figure.value + half) * 60


# ---------------------------------------------------------------------------------------------
# Paths


def resolve_sources(root: Path, doc: str, names: Iterable[str]) -> tuple[list[Path], list[str]]:
    """Existing output files (folders expanded) among the cited names, and names that are not."""
    files: list[Path] = []
    missing: list[str] = []
    for name in names:
        name = name.rstrip(".,;:)")
        if "::" in name:
            continue
        options = [root / Path(doc).parent / name, root / name]
        hit = next((p for p in options if p.exists()), None)
        if hit is None:
            globbed = glob_path(root, name)
            if globbed:
                hits = [Path(g) for g in globbed]
            else:
                missing.append(name)
                continue
        else:
            hits = [hit]
        for path in list(hits):
            if path.suffix == ".toml":  # a run's config: its outputs beside it (NAME_*.json)
                hits += sorted(p for p in path.parent.glob(path.stem + "_*") if p.is_file())
        for path in hits:
            if path.is_dir():
                files += sorted(p for p in path.rglob("*") if p.is_file() and usable(p))
            elif usable(path):
                files.append(path)
    return files, missing


def usable(path: Path) -> bool:
    return path.suffix.lower() not in BINARY_SUFFIXES and path.stat().st_size <= MAX_SOURCE_BYTES


def is_output(root: Path, path: Path) -> bool:
    rel = path.resolve().relative_to(root.resolve()).as_posix()
    return rel.startswith(SOURCE_ROOTS) or (
        rel.startswith("baselines/checkpoints/") and rel.endswith(".json")
    )


def glob_path(root: Path, name: str) -> list[str]:
    """A path with placeholders (<algo>, NAME, seedS, *, {a,b}) as a glob over the tree."""
    pattern = re.sub(r"<[^>]*>", "*", name)
    pattern = re.sub(r"[A-Z][A-Z_]*(?![a-z])", "*", pattern)
    pattern = re.sub(r"\{[^}]*\}", "*", pattern)
    if pattern == name and "*" not in name:
        return []
    return sorted(glob.glob(str(root / pattern), recursive=True))


def path_problems(
    root: Path,
    doc: str,
    line: int,
    text: str,
    check_relative_links: bool = True,
    gone: frozenset[str] = frozenset(),
) -> Iterator[Problem]:
    seen: set[str] = set()
    for match in PATH.finditer(text):
        token = match.group(1).rstrip(".,;:)'\"")
        if token in seen or token in gone or GYM_ID.match(token):
            continue
        seen.add(token)
        offset = text.count("\n", 0, match.start())
        message = check_path(root, doc, token)
        if message:
            yield Problem(doc, line + offset, message)
    for match in RELATIVE_PY.finditer(text):
        token = match.group(1)
        if token.split("/")[0] in ROOTS or token in seen:
            continue
        seen.add(token)
        places = [Path(doc).parent / token, Path(token), Path("siege_mj") / token]
        if not any((root / p).exists() for p in places):
            offset = text.count("\n", 0, match.start())
            yield Problem(
                doc,
                line + offset,
                f"names {token}, which is not a file (looked in {doc}'s "
                "folder, the root and siege_mj/)",
            )
    if check_relative_links:
        for match in LINK.finditer(text):
            target = match.group(2).split("#")[0]
            if not target or re.match(r"\w+:", target) or target in seen:
                continue
            if not (root / Path(doc).parent / target).exists():
                offset = text.count("\n", 0, match.start())
                yield Problem(doc, line + offset, f"links to {target}, which does not exist")
    for match in MODULE.finditer(text):
        token = match.group(1).rstrip(".")
        offset = text.count("\n", 0, match.start())
        message = check_module(root, token)
        if message:
            yield Problem(doc, line + offset, message)


def check_path(root: Path, doc: str, token: str) -> str | None:
    name, _, attribute = token.partition("::")
    if (root / name).exists() or (root / Path(doc).parent / name).exists():
        path = root / name if (root / name).exists() else root / Path(doc).parent / name
        if attribute and not defines(path, attribute):
            return f"names {token}, but {name} defines no {attribute}"
        return None
    if glob_path(root, name):
        return None
    if glob.glob(str(root / name) + ".*") or glob.glob(str(root / name) + "_*"):
        return None  # a prefix of files, as in `--save baselines/checkpoints/team_bc`
    return f"names {name}, which does not exist"


def defines(path: Path, name: str) -> bool:
    if not path.is_file():
        return False
    text = path.read_text(errors="replace")
    return bool(
        re.search(
            rf"^\s*(?:async\s+)?(?:def|class)\s+{name}\b|^\s*{name}\s*(?::[^=]*)?=", text, re.M
        )
        or re.search(rf"^\s*from\s+\S+\s+import\s+.*\b{name}\b", text, re.M)
        or re.search(rf"^\s*import\s+.*\b{name}\b", text, re.M)
    )


def data_packages(root: Path) -> dict[str, str]:
    try:
        project = tomllib.loads((root / "pyproject.toml").read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return {}
    mapping = project.get("tool", {}).get("setuptools", {}).get("package-dir", {})
    return {str(k): str(v) for k, v in mapping.items()}


def check_module(root: Path, dotted: str) -> str | None:
    parts = dotted.split(".")
    mapped = data_packages(root)
    for prefix_len in range(len(parts), 0, -1):
        prefix = ".".join(parts[:prefix_len])
        if prefix in mapped and (root / mapped[prefix]).exists():
            return None
    path = root
    index = 0
    for index, part in enumerate(parts):
        candidate = path / part
        if candidate.is_dir():
            path = candidate
            continue
        if candidate.with_suffix(".py").is_file():
            path = candidate.with_suffix(".py")
            index += 1
            break
        if index > 0 and (path / "__init__.py").is_file():
            break  # a name defined in the package's __init__.py
        return f"names the module {dotted}, but {'.'.join(parts[: index + 1])} does not exist"
    else:
        return None
    module_file = path if path.is_file() else path / "__init__.py"
    for name in parts[index : index + 1]:
        if not defines(module_file, name):
            return f"names {dotted}, but {module_file.relative_to(root)} defines no {name}"
    return None


def python_files(root: Path) -> set[str]:
    """The names of the repository's Python files (under its top folders, no virtualenv)."""
    names = {p.name for p in root.glob("*.py")}
    for top in ROOTS:
        names |= {p.name for p in (root / top).rglob("*.py") if "__pycache__" not in p.parts}
    return names


def bare_module_problems(
    doc: str, line: int, text: str, known: set[str], gone: frozenset[str]
) -> Iterator[Problem]:
    """A bare ``name.py`` (no folder) must be some file of the repository."""
    for match in BARE_PY.finditer(text):
        name = match.group(1)
        if name not in known and name not in gone:
            offset = text.count("\n", 0, match.start())
            yield Problem(doc, line + offset, f"names {name}, which is no file in the repository")


def layout_problems(root: Path, doc: str, code: list[tuple[int, str]]) -> Iterator[Problem]:
    for number, line in code:
        match = LAYOUT_LINE.match(line)
        if not match:
            continue
        package = root / "siege_mj" / match.group(1)
        if not package.is_dir():
            yield Problem(
                doc, number, f"layout names siege_mj/{match.group(1)}/, which is not a folder"
            )
            continue
        for item in re.split(r"[,:;]| and ", re.sub(r"\([^)]*\)", "", match.group(2))):
            word = item.strip()
            if re.fullmatch(r"[a-z][a-z0-9_]*", word) and not (
                (package / f"{word}.py").is_file() or (package / word).is_dir()
            ):
                yield Problem(
                    doc,
                    number,
                    f"layout lists {word!r} in siege_mj/{match.group(1)}/, which has no module "
                    f"{word}.py (modules: {', '.join(sorted(p.stem for p in package.glob('*.py') if p.stem != '__init__'))})",
                )


# ---------------------------------------------------------------------------------------------
# Staleness


def git(root: Path, *args: str) -> str | None:
    try:
        result = subprocess.run(
            ["git", "-C", str(root), *args], capture_output=True, text=True, check=True
        )
    except (OSError, subprocess.CalledProcessError):
        return None
    return result.stdout


def stale_problems(root: Path) -> Iterator[Problem]:
    config_path = root / CONFIG
    if not config_path.exists():
        return
    config = tomllib.loads(config_path.read_text())
    if git(root, "rev-parse", "--git-dir") is None:
        print(f"note: {root} is not a git checkout; staleness not checked", file=sys.stderr)
        return
    for entry in config.get("output", []):
        outputs = [str(p) for p in entry["files"]]
        producers = [str(p) for p in entry["made_by"]]
        unchanged = [str(c) for c in entry.get("unchanged_by", [])]
        for name in outputs + producers:
            if not (root / name).exists():
                yield Problem(CONFIG, 1, f"{name} (declared in an [[output]]) does not exist")
        stamp = git(root, "log", "-1", "--format=%ct", "--", *outputs)
        if not stamp or not stamp.strip():
            continue  # not committed yet: made now
        made = int(stamp.strip())
        log = git(root, "log", f"--since={made + 1}", "--format=%H %ct %s", "--", *producers) or ""
        for row in log.splitlines():
            commit, when, subject = row.split(" ", 2)
            if int(when) <= made or any(commit.startswith(u) for u in unchanged):
                continue
            touched = (
                git(root, "show", "--name-only", "--format=", commit, "--", *producers) or ""
            ).split()
            yield Problem(
                CONFIG,
                1,
                f"{', '.join(outputs)} is older than {commit[:7]} ({subject[:60]}), which changed "
                f"{', '.join(touched)}: re-run `{entry.get('command', '?')}` and commit the output, "
                f"or add {commit[:7]} to unchanged_by with the reason the output stays",
            )


# ---------------------------------------------------------------------------------------------
# The checks


def check(
    root: Path = ROOT, texts: dict[str, str] | None = None, staleness: bool = True
) -> list[Problem]:
    """Every problem in the docs under ``root``; ``texts`` replaces docs' contents (doc path
    relative to the root -> text), e.g. a modified copy in a test."""
    texts = dict(texts or {})
    problems: list[Problem] = []
    cache: dict[Path, Source] = {}
    known = python_files(root)
    for doc in sorted(set(doc_paths(root)) | set(texts)):
        text = texts[doc] if doc in texts else (root / doc).read_text()
        raw, code = blocks_of(doc, text)
        blocks = apply_directives(raw, problems)
        # "gone" markers hold for the whole doc: a path named as history (a removed file)
        gone = frozenset(
            name
            for m in DIRECTIVE.finditer(text)
            if m.group(1) == "gone"
            for name in re.findall(r'"([^"]+)"', m.group(2).partition(":")[0])
        )
        for name in sorted(gone):
            if (root / name).exists():
                problems.append(Problem(doc, 1, f'check-docs gone "{name}": it exists'))
        for number, line in code:
            problems += path_problems(root, doc, number, line, False, gone)
            problems += bare_module_problems(doc, number, line, known, gone)
        if doc == "README.md":
            problems += layout_problems(root, doc, code)
        for block in blocks:
            problems += path_problems(root, doc, block.line, block.text, True, gone)
            problems += bare_module_problems(doc, block.line, block.text, known, gone)
            problems += figure_problems(root, block, cache)
        problems += unused_markers(blocks)
    if staleness:
        problems += stale_problems(root)
    return problems


def cited(root: Path, block: Block) -> tuple[list[Path], list[str]]:
    names = list(block.sources)
    texts = [block.text] + [parent.text for parent in block.parents]
    for text in texts:
        names += [m.group(1) for m in PATH.finditer(COMMENT.sub("", text))]
        names += [m.group(2) for m in LINK.finditer(text)]
        names += [
            m.group(1)
            for m in BARE_FILE.finditer(COMMENT.sub("", text))
            if (root / Path(block.doc).parent / m.group(1)).is_file()
        ]
    for parent in block.parents:
        names += parent.sources
    files, missing = resolve_sources(root, block.doc, names)
    outputs = [f for f in files if is_output(root, f)]
    return list(dict.fromkeys(outputs)), [m for m in missing if m in block.sources]


def unused_markers(blocks: list[Block]) -> Iterator[Problem]:
    """Markers whose figure neither their block nor the table rows under it quote."""
    written: dict[int, set[str]] = {}
    owners: list[Block] = []
    for block in blocks:
        counts = block.counts + [c for parent in block.parents for c in parent.counts]
        texts = {f.text.replace(" ", "") for f in figures(block.text, counts)}
        for owner in [block, *block.parents]:
            written.setdefault(id(owner), set()).update(texts)
            if owner not in owners:
                owners.append(owner)
    for block in owners:
        for marker in block.allow + block.counts:
            if marker.replace(" ", "") not in written.get(id(block), set()):
                yield Problem(
                    block.doc,
                    block.line,
                    f'check-docs marker "{marker}" matches no figure of its block',
                )


def figure_problems(root: Path, block: Block, cache: dict[Path, Source]) -> Iterator[Problem]:
    if block.kind not in ("paragraph", "item", "row"):
        return
    unverified = block.unverified or any(parent.unverified for parent in block.parents)
    allow = block.allow + [a for parent in block.parents for a in parent.allow]
    counts = block.counts + [c for parent in block.parents for c in parent.counts]
    found = figures(block.text, counts)
    if unverified:
        return
    outputs, missing = cited(root, block)
    for name in missing:
        yield Problem(block.doc, block.line, f"check-docs source {name}: no such file")
    checked = [f for f in found if f.text not in allow and f.text.replace(" ", "") not in allow]
    if not checked:
        return
    if not outputs:
        context = " ".join([block.text] + [parent.text for parent in block.parents])
        measuring = MEASURING.search(COMMENT.sub("", context))
        quoted = [f for f in checked if not f.bare]  # counts alone are no measurement
        if measuring and quoted:
            shown = ", ".join(f.text for f in quoted[:6])
            yield Problem(
                block.doc,
                block.line,
                f"quotes {shown}{' ...' if len(quoted) > 6 else ''} from `{measuring.group(0)}` "
                "but cites no committed output (results/ or reports/); cite it, or mark the block "
                "<!-- check-docs unverified: where they come from -->",
            )
        return
    sources = []
    for path in outputs:
        if path not in cache:
            cache[path] = Source(path)
        sources.append(cache[path])
    for figure in checked:
        if any(source.has(low, high) for source in sources for low, high in candidates(figure)):
            continue
        names = ", ".join(str(s.path.relative_to(root)) for s in sources[:4])
        more = f" and {len(sources) - 4} more" if len(sources) > 4 else ""
        yield Problem(
            block.doc,
            block.line + figure.line_offset,
            f'"{figure.text}" is not in {names}{more} (the outputs this block cites); fix the '
            'figure, cite its output, or mark it <!-- check-docs allow "'
            + figure.text
            + '": why it is not a measurement -->',
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path, default=ROOT, help="repository root")
    parser.add_argument("--no-staleness", action="store_true", help="skip the git-based check")
    args = parser.parse_args(argv)
    problems = check(args.root.resolve(), staleness=not args.no_staleness)
    for problem in problems:
        print(problem)
    count = len(problems)
    print(f"check_docs: {count} problem{'s' if count != 1 else ''}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
