# The paper's figures and the executable book.

BOOK_DIR = os.path.join(workflow.basedir, "book")  # the sources live with the Snakefile
BOOK_PAGES = sorted(glob.glob(os.path.join(BOOK_DIR, "*.md"))) + sorted(
    glob.glob(os.path.join(BOOK_DIR, "_static", "*"))) + [
    os.path.join(BOOK_DIR, f) for f in ("_config.yml", "_toc.yml")] + [
    os.path.join(workflow.basedir, "README.md")]  # the appendix includes its commands

rule figures:
    input:
        code=code("figures.py"),
        mesh=PATHS["mesh"],
        rest=PATHS["rest"],
        truth=PATHS["truth"],
        scene=PATHS["scene"],
        video=PATHS["video"],
        tracks=PATHS["tracks"],
        cameras=PATHS["cameras"],
        points=PATHS["points"],
        normalized=PATHS["normalized"],
        displacements=PATHS["displacements"],
        modes=PATHS["modes"],
        metrics=PATHS["metrics"],
    output:
        report(directory(PATHS["figures"]), patterns=["{name}.png"],
               caption="../report/figures.rst", category="Figures"),
    log:
        f"{R}/logs/figures.log",
    benchmark:
        f"{R}/benchmarks/figures.tsv"
    threads: threads_of("figures")
    resources: **main_res("figures")
    params:
        split=config["observe"]["split_column"],
        n_modes=config["model"]["n_modes"],
        normalize=config["observe"]["normalize"],
    script:
        "../scripts/figures.py"


rule views3d:
    input:
        code=code("views3d.py"),
        mesh=PATHS["mesh"],
        rest=PATHS["rest"],
        modes=PATHS["modes"],
        displacements=PATHS["displacements"],
        truth=PATHS["truth"],
        scene=PATHS["scene"],
    output:
        directory(PATHS["views3d"]),
    log:
        f"{R}/logs/views3d.log",
    benchmark:
        f"{R}/benchmarks/views3d.tsv"
    threads: threads_of("views3d")
    resources: **main_res("views3d")
    params:
        normalize=config["observe"]["normalize"],
    script:
        "../scripts/views3d.py"


rule subject:
    input:
        code=code("subject.py"),
        mesh=PATHS["mesh"],
    output:
        figure=report(PATHS["fig_subject"], caption="../report/figures.rst",
                      category="Figures"),
        summary=PATHS["subject"],
    log:
        f"{R}/logs/subject.log",
    benchmark:
        f"{R}/benchmarks/subject.tsv"
    threads: threads_of("subject")
    resources: **main_res("subject")
    params:
        speaker=config["speaker"],
        rig=config["rig"],
        render=config["render"],
        seed=config["seed"],
    script:
        "../scripts/subject.py"


rule book:
    input:
        code=code("book.py", *BOOK_PAGES),
        figures=PATHS["figures"],
        figures_beyond=PATHS["figures_beyond"],
        figure_subject=PATHS["fig_subject"],
        subject=PATHS["subject"],
        views3d=PATHS["views3d"],
        metrics=PATHS["metrics"],
        beyond=PATHS["beyond"],
        diagnostics=PATHS["diagnostics"],
        # The claims across the seeds, when a seed study is configured (results chapter).
        claims=[f"{R}/study/claims.json"] if POINTS else [],
        sweep=[f"{R}/study/sweep.csv"] if POINTS else [],
        # The observation targets across the seeds (observations chapter).
        targets=[f"{R}/study/observation_targets.json"] if POINTS else [],
        # Offered for download (lipphys.paper.book.DOWNLOADS).
        downloads=[PATHS[k] for k in ("table1", "mesh_vtk", "sheet")],
        pages=BOOK_PAGES,
    output:
        index=PATHS["book"],
    log:
        f"{R}/logs/book.log",
    benchmark:
        f"{R}/benchmarks/book.tsv"
    threads: threads_of("book")
    resources: **main_res("book")
    params:
        snakefile=workflow.main_snakefile,
        book_dir=BOOK_DIR,
        results=R,
        config=config,
    script:
        "../scripts/book.py"
