# The synthetic experiment (paper section 3's footage): speaker, camera-mirror rig, video.

rule speaker:
    input:
        code=code("speaker.py"),
        mesh=P("mesh"),
    output:
        truth=P("truth"),
    log:
        log_of("speaker"),
    benchmark:
        bench_of("speaker")
    threads: threads_of("speaker")
    resources: **res("speaker")
    params:
        speaker=cfg("speaker"),
        rig=cfg("rig"),
        seed=cfg("seed"),
    script:
        "../scripts/speaker.py"


rule render:
    input:
        code=code("render.py"),
        mesh=P("mesh"),
        truth=P("truth"),
    output:
        video=P("video"),
        sheet=report(P("sheet"), caption="../report/contact_sheet.rst", category="Footage"),
        scene=P("scene"),
    log:
        log_of("render"),
    benchmark:
        bench_of("render")
    threads: threads_of("render")
    resources: **res("render")
    params:
        rig=cfg("rig"),
        render=cfg("render"),
        calibration=cfg("calibration"),
        fps=cfg("speaker", "fps"),
        seed=cfg("seed"),
    script:
        "../scripts/render.py"


# The calibration session depends on the rig, the render settings, the session and the seed
# only: a study point that changes the speaker alone uses its calibration run's
# (calibration_run in common.smk), which this rule makes once.
rule calibration_images:
    input:
        code=code("calibration_images.py"),
    output:
        calibration=directory(P("calibration_images")),
    log:
        log_of("calibration_images"),
    benchmark:
        bench_of("calibration_images")
    threads: threads_of("calibration_images")
    resources: **res("calibration_images")
    params:
        rig=cfg("rig"),
        render=cfg("render"),
        calibration=cfg("calibration"),
        seed=cfg("seed"),
    script:
        "../scripts/calibration_images.py"
