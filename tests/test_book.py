"""The executable book as the DAG built it (and a real browser opening it offline)."""

import html as htmlmod
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from lipphys.core.io import load_json
from lipphys.paper.beyond_figures import BEYOND_FIGURES
from lipphys.paper.book import build_book
from lipphys.paper.figures import FIGURES
from lipphys.paper.subject import SUBJECT_FIGURES

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def html_dir(pipeline):
    d = pipeline / "results/book/html"
    assert (d / "index.html").is_file()
    return d


def test_every_figure_exists_is_referenced_and_shown(pipeline, html_dir):
    sources = "".join(p.read_text() for p in (REPO / "book").glob("*.md"))
    pages = "".join(p.read_text() for p in html_dir.glob("*.html"))
    made = {**{n: "figures" for n in FIGURES}, **{n: "figures_beyond" for n in BEYOND_FIGURES},
            **{n: "figures_subject" for n in SUBJECT_FIGURES}}
    for name, folder in made.items():
        assert (pipeline / "results" / folder / name).stat().st_size > 10_000, name
        assert f"figures/{name}" in sources, f"{name} is not referenced by the book"
        assert (html_dir / "_images" / name).is_file(), f"{name} missing from the HTML"
        assert f"_images/{name}" in pages, f"{name} not shown on any page"


def test_every_paper_figure_is_there_and_captioned_as_the_paper_s(html_dir):
    """Figures 1-9 of the paper each appear once, captioned "Paper figure N" with N from the
    file name; every other figure is captioned as ours; the book adds no running numbers."""
    directive = re.compile(r"```\{figure\} figures/(\S+)\n(?::[^\n]*\n)*\n?([^\n]*)")
    found = {}
    for page in (REPO / "book").glob("*.md"):
        for name, caption in directive.findall(page.read_text()):
            found[name] = caption
    paper = {int(m.group(1)): n for n in found if (m := re.match(r"fig(\d)_", n))}
    assert sorted(paper) == list(range(1, 10)), sorted(paper)
    for name, caption in found.items():
        m = re.match(r"fig(\d)_", name)
        expected = f"Paper figure {m.group(1)}." if m else "Ours (not in the paper)."
        assert caption.startswith(expected), (name, caption)
    pages = "".join(p.read_text() for p in html_dir.glob("*.html"))
    assert "Paper figure 9." in pages and "lipphys.css" in pages
    # Sphinx's running numbers ("Fig. 14") are hidden by the book's style sheet.
    css = (html_dir / "_static" / "lipphys.css").read_text()
    assert re.search(r"\.caption-number\s*\{\s*display:\s*none", css)


def test_table1_in_html_equals_metrics(pipeline, html_dir):
    metrics = load_json(pipeline / "results/metrics/metrics.json")
    page = (html_dir / "results.html").read_text()
    table = re.search(r"<table id='table1'.*?</table>", htmlmod.unescape(page), re.S)
    assert table, "Table 1 not found on the results page"
    for case in ("xyz8", "yz", "xy"):
        row = re.search(rf"<tr data-case='{case}'>(.*?)</tr>", table.group(0), re.S).group(1)
        cells = [float(c) for c in re.findall(r"<td>([^<]+)</td>", row)]
        ours, truth = metrics["table1"][case], metrics["table1_vs_truth"][case]
        paper = metrics["paper"]["table1"][case]
        expected = [ours["modes"], ours["full"], paper["modes"], paper["full"],
                    truth["modes"], truth["full"]]
        np.testing.assert_allclose(cells, [float(f"{v:.3e}") for v in expected], rtol=0)


def test_numbers_in_text_come_from_the_run(pipeline, html_dir):
    metrics = load_json(pipeline / "results/metrics/metrics.json")
    index = htmlmod.unescape((html_dir / "index.html").read_text())
    assert f"{100 * metrics['variance_explained']:.2f}" in index
    beyond = load_json(pipeline / "results/metrics/beyond.json")
    page = htmlmod.unescape((html_dir / "beyond.html").read_text())
    text = " ".join(re.sub(r"<[^>]+>", "", page).split())
    assert f"{beyond['ordinary']['vs_learned']['xy']['ratio']:.2f} (xy)" in text
    table = re.search(r"<table class='table' id='beyond-errors'[^>]*>.*?</table>", page,
                      re.S).group(0)
    for r in (beyond["ordinary"], *beyond["splits"].values()):
        for case in ("xyz8", "yz", "xy"):
            for prior in ("learned", "physical", "combined"):
                assert f"{r['scores'][case][prior]['mse']['paper']:.2e}" in table


def test_notebook_error_fails_the_build(pipeline, tmp_path):
    book = tmp_path / "book"
    shutil.copytree(REPO / "book", book)
    page = book / "conclusions.md"
    page.write_text(page.read_text() + "\n```{code-cell} ipython3\nraise RuntimeError('x')\n```\n")
    with pytest.raises(RuntimeError, match="jupyter-book failed"):
        build_book(book, pipeline / "results", tmp_path / "out")


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


OFFLINE = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=127.0.0.1:9",
           "--allow-file-access-from-files", "--virtual-time-budget=15000"]


PAGES = ["index.html", "model.html", "observations.html", "training.html", "results.html",
         "beyond.html", "conclusions.html", "appendix.html", "source.html"]


def page_requests(netlog):
    """Network requests a page made (Chromium's NetLog): those the browser starts for itself
    (updates, accounts) have no origin; a page opened from ``file://`` has the origin
    ``file://``."""
    import json

    log = json.loads(netlog.read_text())
    kinds = {v: k for k, v in log["constants"]["logEventTypes"].items()}
    return sorted({e["params"]["url"] for e in log["events"]
                   if kinds.get(e["type"]) == "URL_REQUEST_START_JOB"
                   and "url" in e.get("params", {})
                   and str(e["params"].get("initiator", "")).startswith("file")
                   and not e["params"]["url"].startswith("file:")})


@pytest.mark.parametrize("page", PAGES)
def test_browser_renders_every_page_offline(html_dir, page, tmp_path):
    """Each page in headless Chromium with the network cut off: it asks for nothing over the
    network, its math is typeset (no raw TeX left), no Markdown table is left as text, every
    image it shows exists, and its screenshot at 1280 px is not blank."""
    browser = _chromium()
    if browser is None:
        pytest.skip("Chromium is not installed (`make test` installs Debian's chromium with "
                    "apt-get when run as root; see the README)")
    url = (html_dir / page).resolve().as_uri()
    profile = ["--user-data-dir=" + str(tmp_path / "profile")]
    netlog = tmp_path / "netlog.json"
    dom = subprocess.run([browser, *OFFLINE, *profile, f"--log-net-log={netlog}",
                          "--dump-dom", url], capture_output=True, text=True,
                         timeout=120).stdout
    assert "<body" in dom
    assert page_requests(netlog) == [], f"{page} asked the network for {page_requests(netlog)}"
    text = re.sub(r"<(script|style)[^>]*>.*?</\1>", "", dom, flags=re.S)
    if 'class="math' in (html_dir / page).read_text():  # the page has formulas
        assert "mjx-container" in dom, "MathJax did not typeset the math"
    plain = re.sub(r"<mjx-.*?</mjx-container>", "", text, flags=re.S)
    plain = re.sub(r"<(pre|code)[^>]*>.*?</\1>", "", plain, flags=re.S)  # code may hold $
    assert not re.search(r"\\\(|\$\$|\\frac", plain), "raw math left"
    words = re.sub(r"<[^>]+>", " ", plain)
    assert not re.search(r"\|\s*-{3,}\s*\|", words), "a Markdown table left as text"
    for src in re.findall(r'<img[^>]+src="([^"]+)"', dom):
        if not src.startswith("data:"):
            assert (html_dir / src).is_file(), f"{page}: image {src} is missing"
    shot = tmp_path / "shot.png"
    subprocess.run([browser, *OFFLINE, *profile, "--window-size=1280,900",
                    f"--screenshot={shot}", url], capture_output=True, timeout=120)
    import cv2

    img = cv2.imread(str(shot))
    assert img is not None and img.std() > 10, "the screenshot is blank"


def test_appendix_reruns_downloads_and_times_every_rule(pipeline, html_dir):
    """The appendix shows the README's commands (included, one source), the rule graph as an
    image, time and memory of every job of the run, every pinned package, and the run's data
    files for download."""
    page = htmlmod.unescape((html_dir / "appendix.html").read_text())
    text = " ".join(re.sub(r"<[^>]+>", "", page).split())
    assert "make test # create/update the same .venv" in text
    assert "--forcerun mesh" in text
    section = page[page.index('id="the-rule-graph"'):page.index('id="time-and-memory-per-rule"')]
    graph = re.search(r'<img[^>]+src="(_images/[^"]+\.png)"', section)
    assert graph and (html_dir / graph.group(1)).stat().st_size > 10_000
    jobs = {p.stem for p in (pipeline / "results" / "benchmarks").glob("*.tsv")}
    table = re.search(r"<table class='table' id='rule-times'>.*?</table>", page, re.S).group(0)
    shown = set(re.findall(r"<tr><td>([a-z0-9_]+)</td>", table))
    # The book's own job is in the table too: timed, or (on a first build) said to be timed
    # after the page is made.
    assert jobs and shown == jobs | {"book"}, (jobs | {"book"}) ^ shown
    versions = re.search(r"<table class='table' id='versions'>.*?</table>", page, re.S).group(0)
    pinned = [line.split("==")[0] for line in (REPO / "requirements.txt").read_text()
              .splitlines() if "==" in line]
    for package in pinned:
        assert f"<td>{package}</td>" in versions, package
    from lipphys.paper.book import DOWNLOADS

    for rel in DOWNLOADS:
        name = Path(rel).name
        assert re.search(rf'href="_downloads/[0-9a-f]+/{re.escape(name)}"', page), name
        assert list(html_dir.glob(f"_downloads/*/{name}")), name


def test_every_figure_says_where_it_comes_from(html_dir):
    """Under every figure: the rule, the function (linked to its code on the source page, an
    anchor that exists), the commit and the config keys that made it."""
    from lipphys.paper.book import figure_sources

    source = (html_dir / "source.html").read_text()
    seen = set()
    for page in html_dir.glob("*.html"):
        text = htmlmod.unescape(page.read_text())
        shown = re.findall(r'<img alt="[^"]*" src="_images/([a-z0-9_]+\.png)"', text)
        lines = dict(re.findall(r"<p class='provenance' data-figure='([^']+)'>(.*?)</p>", text,
                                re.S))
        for name in shown:
            if name not in figure_sources():
                continue  # an image a notebook drew (the rule graph), not a figure file
            assert name in lines, f"{page.name}: {name} has no provenance"
            rule, module, fn, keys = figure_sources()[name]
            line = lines[name]
            assert f"<code>{rule}</code>" in line and f"{module}.{fn}" in line
            assert re.search(r"commit <code>[0-9a-f]{10}</code>", line), line
            anchor = re.search(r"href='source\.html#([^']+)'", line).group(1)
            assert f'id="{anchor}"' in source, anchor
            seen.add(name)
    assert seen == set(figure_sources()), set(figure_sources()) - seen


def test_the_snakemake_report_is_made_beside_the_book_and_linked_from_it(pipeline, html_dir):
    """``make`` writes the Snakemake report (the Makefile's command, run here as it is
    there) where the appendix's link points: the rule graph, every job and the figures."""
    import sys

    command = re.search(r"\$\(BIN\)/snakemake (--report (\S+).*)", (REPO / "Makefile")
                        .read_text())
    args, report = command.group(1).split(), command.group(2)
    snakemake = Path(sys.executable).with_name("snakemake")
    res = subprocess.run([str(snakemake), "--snakefile", str(REPO / "Snakefile"),
                          "--directory", str(pipeline), *args], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    page = (html_dir / "appendix.html").read_text()
    link = re.search(r'href="([^"]*report\.html)"', page).group(1)
    # the appendix lives in results/book/html; the report path is relative to the workdir
    assert (html_dir / link).resolve() == (pipeline / report).resolve(), link
    text = (pipeline / report).read_text(errors="replace")
    assert len(text) > 100_000 and "fig4_rays.png" in text and "track" in text


def test_every_page_says_where_its_numbers_come_from(html_dir):
    """Each page whose text quotes the run's numbers ends with the files it read, each with
    the rule and the function (linked to its code on the source page) that made it."""
    from lipphys.paper.book import DATA_SOURCES

    source = (html_dir / "source.html").read_text()
    quoting = {"index", "model", "observations", "training", "results", "beyond",
               "conclusions"}
    for name in quoting:
        text = htmlmod.unescape((html_dir / f"{name}.html").read_text())
        block = re.search(r"<div class='provenance' data-numbers='([^']+)'>(.*?)</div>", text,
                          re.S)
        assert block, f"{name}.html does not say where its numbers come from"
        files = block.group(1).split()
        assert files and set(files) <= set(DATA_SOURCES), files
        for item, rel in zip(re.findall(r"<li>(.*?)</li>", block.group(2), re.S), files,
                             strict=True):
            rule, module, fn = DATA_SOURCES[rel]
            assert f"<code>{rel}</code>" in item and f"<code>{rule}</code>" in item, item
            anchor = re.search(r"href='source\.html#([^']+)'", item).group(1)
            assert f'id="{anchor}"' in source, anchor


def test_every_table_says_where_its_numbers_come_from(html_dir):
    """Every table of the run's numbers is followed by the files it was read from, each with
    its rule and its function's source link (the appendix's tables name their own sources:
    the benchmark files and the pinned requirements)."""
    from lipphys.paper.book import DATA_SOURCES

    source = (html_dir / "source.html").read_text()
    n_tables = 0
    for page in html_dir.glob("*.html"):
        if page.name in ("appendix.html", "source.html", "genindex.html", "search.html"):
            continue
        text = htmlmod.unescape(page.read_text())
        for table in re.finditer(r"<table[^>]*?(?:id='([^']+)')?[^>]*>.*?</table>", text, re.S):
            n_tables += 1
            after = text[table.end():table.end() + 3000]
            line = re.match(r"\s*(?:</div>)?\s*<p class='provenance' data-table='([^']+)'>"
                            r"(.*?)</p>", after, re.S)
            assert line, f"{page.name}: table {table.group(1)} has no provenance"
            assert table.group(1) in (None, line.group(1)), (table.group(1), line.group(1))
            files = re.findall(r"<code>([a-z0-9_/]+\.(?:json|npz|csv))</code>", line.group(2))
            assert files and set(files) <= set(DATA_SOURCES), files
            for anchor in re.findall(r"href='source\.html#([^']+)'", line.group(2)):
                assert f'id="{anchor}"' in source, anchor
    assert n_tables >= 11, n_tables  # Table 1, R2, R3, O1, T1, B1-B6 (R4 with a study)


def test_each_data_source_is_what_its_rule_runs_and_keys_come_from_the_rules():
    """Each results file's named function is what its rule's script calls, and a rule's
    config keys are read from its params in the rule files (no list to drift)."""
    from lipphys.paper.book import DATA_SOURCES, rule_config_keys

    for rel, (rule, module, fn) in DATA_SOURCES.items():
        script = (REPO / "workflow" / "scripts" / f"{rule}.py").read_text()
        assert re.search(rf"from {re.escape(module)} import [^\n]*\b{fn}\b", script), rel
        rules = "".join(p.read_text() for p in (REPO / "workflow" / "rules").glob("*.smk"))
        assert rel in rules, f"{rel} is no output path of the workflow"
    assert rule_config_keys("learn") == ("model.n_modes", "model.n_train", "speaker.n_frames")
    assert rule_config_keys("figures") == ("observe.split_column", "model.n_modes",
                                           "observe.normalize")
    assert rule_config_keys("no_such_rule") == ("?",)


def test_the_pages_read_the_figure_sources_the_build_made(tmp_path, monkeypatch):
    """Each page's kernel reads the figure sources from the file the build wrote (it need
    not import every figure module): the same table as computed, every figure in it."""
    import json

    from lipphys.paper import book

    computed = book.figure_sources()
    assert set(computed) == set(FIGURES) | set(BEYOND_FIGURES) | set(SUBJECT_FIGURES)
    made = tmp_path / "figure_sources.json"
    made.write_text(json.dumps(computed))
    monkeypatch.setenv(book.FIGURE_SOURCES_ENV, str(made))
    assert book.figure_sources() == computed
    made.write_text(json.dumps({"x.png": ["r", "m", "f", ["a.b"]]}))  # the file is what counts
    assert book.figure_sources() == {"x.png": ("r", "m", "f", ("a.b",))}


def test_a_page_cannot_read_a_file_without_a_source(tmp_path, monkeypatch):
    from lipphys.paper import book

    monkeypatch.setenv("LIPPHYS_RESULTS", str(tmp_path))
    with pytest.raises(KeyError, match="not in lipphys.paper.book.DATA_SOURCES"):
        book.load("observe/tracks.npz")


@pytest.mark.parametrize("view", ["initial.html", "rest.html", "modes.html",
                                  "deformation.html"])
def test_3d_views_render_offline_and_are_embedded(html_dir, view, tmp_path):
    """Each 3D view is embedded in a page, is one self-contained file (vtk.js inline: no
    script or style fetched from anywhere) and draws the lips -- a canvas that is not blank
    -- in a browser with the network cut off (WebGL in software)."""
    path = html_dir / "_static" / "views" / view
    pages = "".join(p.read_text() for p in html_dir.glob("*.html"))
    assert f'src="_static/views/{view}"' in pages, f"{view} is not embedded in any page"
    text = path.read_text()
    assert not re.search(r"<(script|link)[^>]+(src|href)=[\"']https?:", text), "fetches"
    browser = _chromium()
    if browser is None:
        pytest.skip("Chromium is not installed (`make test` installs Debian's chromium with "
                    "apt-get when run as root; see the README)")
    shot = tmp_path / "view.png"
    webgl = ["--use-gl=swiftshader", "--enable-unsafe-swiftshader"]
    subprocess.run([browser, *OFFLINE, *webgl, "--user-data-dir=" + str(tmp_path / "p"),
                    "--window-size=900,560", f"--screenshot={shot}", path.resolve().as_uri()],
                   capture_output=True, timeout=120)
    import cv2

    img = cv2.imread(str(shot))
    assert img is not None
    drawn = (np.abs(img.astype(int) - 255).sum(axis=2) > 60).mean()
    assert drawn > 0.02, f"{view}: only {100 * drawn:.2f} % of the canvas is drawn"


def test_the_whole_book_is_under_25_mb_and_loads_no_cdn_mathjax(html_dir):
    """The book's size target (25 MB, everything a reader downloads: pages, images, data, 3D
    views, the offline MathJax pruned of the bundles no page loads)."""
    from lipphys.paper.book import MATHJAX_UNUSED

    size = sum(p.stat().st_size for p in html_dir.rglob("*") if p.is_file())
    assert size < 25e6, f"the book is {size / 1e6:.1f} MB"
    mathjax = html_dir / "_static" / "mathjax"
    assert (mathjax / "tex-chtml.js").is_file()
    assert not any((mathjax / name).exists() for name in MATHJAX_UNUSED)
    # no source map is left, and no page or script the pages load asks for one by a request
    # that would fail offline: browsers fetch them only with the developer tools open.
    assert not list((html_dir / "_static").rglob("*.map"))


def test_pruning_source_maps_removes_only_maps(tmp_path):
    from lipphys.paper.book import prune_source_maps

    (tmp_path / "_static" / "scripts").mkdir(parents=True)
    (tmp_path / "_static" / "scripts" / "a.js").write_text("x//# sourceMappingURL=a.js.map")
    (tmp_path / "_static" / "scripts" / "a.js.map").write_text("{}" * 50)
    (tmp_path / "_static" / "b.css.map").write_text("{}")
    assert prune_source_maps(tmp_path) == 102
    assert [p.name for p in (tmp_path / "_static").rglob("*")
            if p.is_file()] == ["a.js"]


def test_provenance_names_the_commit_and_says_when_the_code_differed(monkeypatch):
    from lipphys.paper import book

    monkeypatch.setattr(book, "tree_changed", lambda: False)
    assert book._commit("0123456789abcdef") == "<code>0123456789</code>"
    monkeypatch.setattr(book, "tree_changed", lambda: True)
    assert book._commit("0123456789abcdef") == "<code>0123456789</code> with uncommitted changes"
    assert book._commit("unknown") == "unknown (not a git checkout)"
