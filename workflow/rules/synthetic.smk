# The embedded default: synthetic trials from the bundled simulator, made only
# when the raw folder holds no trial. "before": the nominal cast preset;
# "after": the trajectory shaped from the "before" trials (shaping.smk).


rule make_trial:
    input:
        trajectory=synthetic_trajectory,
    output:
        csv="results/synthetic/{cast}_{condition}_{k}.csv",
        sidecar="results/synthetic/{cast}_{condition}_{k}.json",
    log:
        "logs/make_trial/{cast}_{condition}_{k}.log",
    params:
        config=CONFIG_FILE,
        flags=synthetic_flags,
        frac=SYN["rod_perturbation_frac"],
        noise=SYN["noise_mm"],
        version=SYN["format_version"],
        units=SYN["units"],
        cfg_hash=MAKE_TRIAL_CONFIG_HASH,
        code=PKG_FINGERPRINT,
    shell:
        "flycast make-trial --config {params.config:q} --cast {wildcards.cast}"
        " --condition {wildcards.condition} {params.flags}"
        " --perturbation-frac {params.frac} --noise-mm {params.noise}"
        " --format-version {params.version} --units {params.units}"
        " --out {output.csv:q} > {log:q} 2>&1"
