# The paper's figures and the executable book (issue 6).

BOOK_DIR = os.path.join(workflow.basedir, "book")  # the sources live with the Snakefile

rule figures:
    input:
        mesh="results/model/initial_mesh.npz",
        rest="results/model/rest_model.npz",
        truth="results/synth/truth.npz",
        scene="results/synth/scene.json",
        video="results/synth/footage.avi",
        tracks="results/observe/tracks.npz",
        cameras="results/observe/cameras.json",
        points="results/observe/points3d.npz",
        normalized="results/observe/normalized.npz",
        displacements="results/train/displacements.npz",
        modes="results/train/modes.npz",
        metrics="results/metrics/metrics.json",
    output:
        directory("results/figures"),
    log:
        "results/logs/figures.log",
    benchmark:
        "results/benchmarks/figures.tsv"
    params:
        split=config["observe"]["split_column"],
        n_modes=config["model"]["n_modes"],
    script:
        "../scripts/figures.py"


rule book:
    input:
        figures="results/figures",
        metrics="results/metrics/metrics.json",
        diagnostics="results/observe/diagnostics.json",
        pages=sorted(glob.glob(os.path.join(BOOK_DIR, "*.md")))
        + [os.path.join(BOOK_DIR, f) for f in ("_config.yml", "_toc.yml")],
    output:
        index="results/book/html/index.html",
    log:
        "results/logs/book.log",
    benchmark:
        "results/benchmarks/book.tsv"
    params:
        snakefile=workflow.main_snakefile,
        book_dir=BOOK_DIR,
    script:
        "../scripts/book.py"
