"""Build the executable book: copy the sources and figures, record the rule graph, run
Jupyter Book 1.x with warnings as errors, and place the HTML under ``results/book/html``."""

from __future__ import annotations

import functools
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

#: The run's files each results page offers for download (paths under ``results/``).
DOWNLOADS = ("metrics/metrics.json", "metrics/table1.csv", "metrics/beyond.json",
             "observe/diagnostics.json", "model/initial_mesh.vtk", "synth/contact_sheet.png")


def build_book(book_dir, results_dir, out_dir, snakefile=None, config=None, log=None):
    """Build the book from ``book_dir`` against ``results_dir`` into ``out_dir/html``.

    Raises
    ------
    RuntimeError
        If Jupyter Book reports an error or a warning (a notebook cell that fails included),
        with the tail of its output.
    """
    book_dir, results_dir, out_dir = (Path(p).resolve() for p in (book_dir, results_dir,
                                                                  out_dir))
    src = out_dir / "src"
    # Always from scratch: Sphinx skips pages whose sources look unchanged, and the results
    # they read may have changed.
    for stale in (src, out_dir / "build"):
        if stale.exists():
            shutil.rmtree(stale)
    shutil.copytree(book_dir, src)
    shutil.copytree(results_dir / "figures", src / "figures")
    # The views you can turn (rule views3d), served with the book's static files.
    if (results_dir / "views3d").is_dir():
        shutil.copytree(results_dir / "views3d", src / "_static" / "views", dirs_exist_ok=True)
    # The section-6.1 chapter's figures (rule beyond_figures) beside the paper's.
    for extra in ("figures_beyond", "figures_subject"):
        if (results_dir / extra).is_dir():
            shutil.copytree(results_dir / extra, src / "figures", dirs_exist_ok=True,
                            ignore=shutil.ignore_patterns("*.json"))
    # The README's commands are the book's too (one source, included by the appendix), and
    # the run's data files are offered for download.
    readme = Path(book_dir).parent / "README.md"
    if readme.is_file():
        shutil.copy(readme, src / "README.md")
    data = src / "data"
    data.mkdir()
    for rel in DOWNLOADS:
        if (results_dir / rel).is_file():
            shutil.copy(results_dir / rel, data / Path(rel).name)
    write_source_page(src / "source.md", src / "code")
    if config is not None:
        import yaml

        (src / "config_used.yaml").write_text(yaml.safe_dump(dict(config), sort_keys=False))
    if snakefile is not None:
        # Only the DAG's shape: the stage checks passed when the results were made.
        graph = subprocess.run(
            [str(Path(sys.executable).with_name("snakemake")), "--snakefile", str(snakefile),
             "--directory", str(results_dir.parent), "--rulegraph", "--nolock", "--quiet"],
            capture_output=True, text=True, env=dict(os.environ, LIPPHYS_DAG_ONLY="1"))
        (src / "rulegraph.dot").write_text(graph.stdout if graph.returncode == 0 else "")
    sources = out_dir / "figure_sources.json"
    sources.write_text(json.dumps(figure_sources(), indent=1))
    env = dict(os.environ, LIPPHYS_RESULTS=str(results_dir), PYDEVD_DISABLE_FILE_VALIDATION="1",
               **{FIGURE_SOURCES_ENV: str(sources)})
    jb = Path(sys.executable).with_name("jupyter-book")
    res = subprocess.run([str(jb), "build", str(src), "--path-output", str(out_dir / "build"),
                          "-W", "-n", "--keep-going"], capture_output=True, text=True, env=env)
    if log is not None:
        log.info("%s", res.stdout[-3000:])
    if res.returncode != 0:
        raise RuntimeError(f"jupyter-book failed ({res.returncode}):\n{res.stdout[-4000:]}\n"
                           f"{res.stderr[-2000:]}")
    html = out_dir / "html"
    if html.exists():
        shutil.rmtree(html)
    shutil.copytree(out_dir / "build" / "_build" / "html", html)
    prune_mathjax(html)
    prune_source_maps(html)
    return html / "index.html"


def prune_source_maps(html):
    """Delete the themes' JavaScript and CSS source maps (``*.map``, about 2.5 MB) from a built
    book: a browser asks for one only when its developer tools are open, and then lacking it
    costs nothing but the original file names in the debugger.

    Returns
    -------
    int
        Bytes removed.
    """
    removed = 0
    for path in (Path(html) / "_static").rglob("*.map"):
        removed += path.stat().st_size
        path.unlink()
    return removed


#: MathJax bundles the pages do not load (they load ``tex-chtml.js``, which takes its fonts
#: from ``output/chtml``): the other combined builds, the SVG output, and ``latest.js``, which
#: would fetch MathJax from a CDN.
MATHJAX_UNUSED = ("tex-chtml-full.js", "tex-chtml-full-speech.js", "tex-mml-chtml.js",
                  "tex-mml-svg.js", "tex-svg.js", "tex-svg-full.js", "mml-chtml.js",
                  "mml-svg.js", "node-main.js", "latest.js", "output/svg", "output/svg.js")


def prune_mathjax(html):
    """Delete the offline MathJax's unused bundles from a built book (a third of its size);
    refuses when a page loads one of them."""
    mathjax = Path(html) / "_static" / "mathjax"
    if not mathjax.is_dir():
        return
    pages = "".join(p.read_text() for p in Path(html).glob("*.html"))
    used = [name for name in MATHJAX_UNUSED if f"mathjax/{name}" in pages]
    if used:
        raise RuntimeError(f"the book's pages load MathJax's {used}: keep them")
    for name in MATHJAX_UNUSED:
        target = mathjax / name
        if target.is_dir():
            shutil.rmtree(target)
        elif target.exists():
            target.unlink()


#: Every results file the book's text takes numbers from: path under ``results/`` ->
#: (rule, module, function that computes it).
DATA_SOURCES = {
    "model/initial_mesh.npz": ("mesh", "lipphys.model.model_file", "initial_model"),
    "synth/truth.npz": ("speaker", "lipphys.synth.occlusion", "filmed_performance"),
    "observe/points3d.npz": ("triangulate", "lipphys.observe.triangulate",
                             "triangulate_tracks"),
    "observe/diagnostics.json": ("diagnostics", "lipphys.evaluate.diagnostics",
                                 "observation_diagnostics"),
    "model/rest_model.npz": ("rest_state", "lipphys.model.deform", "rest_state"),
    "train/displacements.npz": ("deform", "lipphys.model.deform", "deform_clip"),
    "train/modes.npz": ("learn", "lipphys.learn.modes", "snapshot_pca"),
    "metrics/metrics.json": ("evaluate", "lipphys.evaluate.table1", "evaluate_run"),
    "metrics/beyond.json": ("beyond", "lipphys.evaluate.beyond", "run_ordinary"),
    "study/claims.json": ("study", "lipphys.evaluate.claims", "judge_claims"),
    "study/sweep.csv": ("study", "lipphys.evaluate.study", "study_rows"),
    "study/observation_targets.json": ("study", "lipphys.evaluate.study",
                                       "targets_across_seeds"),
    "figures_subject/subject.json": ("subject", "lipphys.paper.subject", "make_subject"),
}
#: The results files this kernel's page has read through ``load`` (one kernel per page).
_LOADED = []


@functools.cache
def rule_config_keys(rule):
    """The config keys a rule passes as ``params`` (``cfg("a", "b")`` or ``config["a"]["b"]``
    in its block of ``workflow/rules/*.smk``), read from the rule files so that no list of
    them can drift from the workflow (once per rule and process: every provenance line asks).

    Returns
    -------
    tuple of str
        Dotted keys, in order of first appearance; ``("?",)`` without the rule files.
    """
    text = "\n".join(p.read_text() for p in sorted((repo_dir() / "workflow" / "rules")
                                                    .glob("*.smk")))
    found = re.search(rf"^rule {re.escape(rule)}:\n(.*?)(?=^rule |\Z)", text, re.S | re.M)
    if found is None:
        return ("?",)
    params = re.search(r"^    params:\n(.*?)(?=^    \w+:|\Z)", found.group(1), re.S | re.M)
    if params is None:
        return ()
    keys = []
    for call in re.finditer(r'cfg\(((?:"\w+"(?:,\s*)?)+)\)|config((?:\["\w+"\])+)',
                            params.group(1)):
        key = ".".join(re.findall(r'"(\w+)"', call.group(1) or call.group(2)))
        if key not in keys:
            keys.append(key)
    return tuple(keys)


#: Set by ``build_book``: a JSON file holding ``figure_sources()``, made once per build, so
#: that each page's kernel need not import every figure module (a second a page).
FIGURE_SOURCES_ENV = "LIPPHYS_FIGURE_SOURCES"


def figure_sources():
    """Every figure of the book: file name -> (rule, module, function name, config keys)."""
    made = os.environ.get(FIGURE_SOURCES_ENV)
    if made:
        return {name: (rule, module, fn, tuple(keys))
                for name, (rule, module, fn, keys) in json.loads(Path(made).read_text()).items()}
    from lipphys.paper.beyond_figures import BEYOND_FIGURES
    from lipphys.paper.figures import FIGURES
    from lipphys.paper.subject import SUBJECT_FIGURES

    out = {name: ("figures", "lipphys.paper.figures", fn, rule_config_keys("figures"))
           for name, fn in FIGURES.items()}
    out.update({name: ("beyond_figures", "lipphys.paper.beyond_figures", fn.__name__,
                       rule_config_keys("beyond_figures")) for name, fn in BEYOND_FIGURES.items()})
    out.update({name: ("subject", "lipphys.paper.subject", fn, rule_config_keys("subject"))
                for name, fn in SUBJECT_FIGURES.items()})
    return out


def _sources():
    """(rule, module, function) of every figure and every data file, once each."""
    seen = {(r, m, f) for r, m, f, _ in figure_sources().values()}
    return sorted(seen | set(DATA_SOURCES.values()), key=lambda s: (s[1], s[2]))


def _anchor(function):
    return "src-" + function.replace("_", "-")


def write_source_page(page, code_dir):
    """The book's source page: the code of every function that draws a figure or computes a
    number the text quotes (Sphinx ``literalinclude`` of the module, ``:pyobject:``), under
    an anchor that each figure's and each page's provenance links to."""
    import importlib

    code_dir.mkdir(parents=True, exist_ok=True)
    lines = ["# Source of the figures and numbers", "",
             "The code of every function that draws a figure of this book or computes a number "
             "its text quotes, as it ran (copied from the package when the book was built).",
             ""]
    for module in sorted({m for _, m, _ in _sources()}):
        path = Path(importlib.import_module(module).__file__)
        shutil.copy(path, code_dir / path.name)
        lines += [f"## `{module}`", ""]
        for rule, mod, fn in _sources():
            if mod != module:
                continue
            lines += [f"({_anchor(fn)})=", f"### `{fn}` (rule `{rule}`)", "",
                      f"```{{literalinclude}} code/{path.name}", f":pyobject: {fn}",
                      ":language: python", "```", ""]
    page.write_text("\n".join(lines))


def _made_by(rule, module, fn, keys, commit):
    cfg = ", ".join(f"<code>{k}</code>" for k in keys) or "none of its own"
    return (f"rule <code>{rule}</code> with <a href='source.html#{_anchor(fn)}'><code>"
            f"{module}.{fn}</code></a>, commit {commit}; config: {cfg} "
            f"and what its inputs depend on (<a href='appendix.html'>the run's config</a>)")


def _data_made_by(name, commit=None):
    """``_made_by`` for a results file of ``DATA_SOURCES``."""
    rule, module, fn = DATA_SOURCES[name]
    return _made_by(rule, module, fn, rule_config_keys(rule), _commit(commit))


def _commit(commit=None):
    """The commit as HTML: its id, and whether the code that ran differed from it."""
    commit = commit or commit_id()
    if commit == "unknown":
        return "unknown (not a git checkout)"
    return f"<code>{commit[:10]}</code>" + (" with uncommitted changes" if tree_changed() else "")


def provenance(name, commit=None):
    """The line under a figure: the rule, the function (linked to its source page), the
    commit and the config keys that made it.

    Returns
    -------
    IPython.display.HTML
    """
    from IPython.display import HTML

    rule, module, fn, keys = figure_sources()[name]
    return HTML(f"<p class='provenance' data-figure='{name}'>Made by "
                f"{_made_by(rule, module, fn, keys, _commit(commit))}.</p>")


def table_provenance(table, *names, commit=None):
    """The line under a table: the results files its numbers come from, each with the rule
    and the function (linked to its source) that made it.

    Parameters
    ----------
    table : str
        The table's id.
    names : str
        Paths under ``results/`` (keys of ``DATA_SOURCES``).

    Returns
    -------
    str
        HTML, to follow the table's own HTML.
    """
    made = "; ".join(f"<code>{n}</code>, made by {_data_made_by(n, commit)}" for n in names)
    return f"<p class='provenance' data-table='{table}'>From {made}.</p>"


def numbers_provenance(commit=None):
    """Where the numbers of this page's text come from: each results file the page read
    through ``load``, with the rule and the function (linked to its source) that made it.

    Returns
    -------
    IPython.display.HTML
    """
    from IPython.display import HTML

    if not _LOADED:
        raise RuntimeError("this page has read no results through lipphys.paper.book.load")
    names = list(dict.fromkeys(_LOADED))
    items = "".join(f"<li><code>{n}</code>: made by {_data_made_by(n, commit)}</li>"
                    for n in names)
    return HTML(f"<div class='provenance' data-numbers='{' '.join(names)}'>"
                f"<p>The numbers in this page's text and tables are read from:</p>"
                f"<ul>{items}</ul></div>")


def repo_dir():
    """The repository this package was installed from (editable), where the pinned
    requirements and the git history are -- not necessarily where the results are."""
    return Path(__file__).resolve().parents[2]


@functools.lru_cache(maxsize=1)
def commit_id():
    """The repository's commit, ``"unknown"`` outside a git checkout (asked once per
    process: every figure's provenance line needs it)."""
    try:
        return subprocess.run(["git", "-C", str(repo_dir()), "rev-parse", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


@functools.lru_cache(maxsize=1)
def tree_changed():
    """Whether the package's or the workflow's tracked files differ from the commit (then
    the commit alone does not say what code made the results)."""
    try:
        out = subprocess.run(["git", "-C", str(repo_dir()), "status", "--porcelain",
                              "--untracked-files=no", "--", "lipphys", "workflow", "book",
                              "Snakefile", "config.yaml"],
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return False
    return bool(out.strip())


def results_dir():
    """The results folder the notebooks read (set by ``build_book``)."""
    return Path(os.environ.get("LIPPHYS_RESULTS", "results"))


def load(name):
    """A results file for the notebooks: ``.json`` as dict, ``.npz`` as dict of arrays,
    ``.csv`` as a list of rows (dicts of strings)."""
    from lipphys.core.io import load_json, load_npz

    if name not in DATA_SOURCES:
        raise KeyError(f"{name}: not in lipphys.paper.book.DATA_SOURCES; add the rule and the "
                       "function that make it, so that the page can say where its numbers "
                       "come from")
    if name not in _LOADED:
        _LOADED.append(name)
    path = results_dir() / name
    if path.suffix == ".csv":
        import csv

        with open(path, newline="") as fh:
            return list(csv.DictReader(fh))
    return load_json(path) if path.suffix == ".json" else load_npz(path)


def rule_layers(dot_text):
    """Rules and edges from Snakemake's ``--rulegraph`` DOT text, with a layer per rule
    (longest path from a source), for drawing the DAG without Graphviz.

    Returns
    -------
    names : dict id -> rule name
    edges : list of (id, id)
    layer : dict id -> int
    """
    import re

    names = dict(re.findall(r"^\s*(\d+)\[label = \"([^\"]+)\"", dot_text, re.M))
    edges = re.findall(r"^\s*(\d+) -> (\d+)", dot_text, re.M)
    layer = {n: 0 for n in names}
    for _ in range(len(names)):
        for a, b in edges:
            layer[b] = max(layer[b], layer[a] + 1)
    return names, edges, layer
