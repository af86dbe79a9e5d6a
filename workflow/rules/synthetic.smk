# The bundled simulator playing the lab (only with an empty raw folder): each take of
# the plan plays its robot file on a rod with its own seeded perturbation and marker
# noise, and is written as a Motive CSV export, as a lab's take would be.


rule make_take:
    input:
        trajectory=take_trajectory,
    output:
        csv="results/synthetic/{trial}.csv",
        sidecar="results/synthetic/{trial}.json",
    log:
        "logs/make_take/{trial}.log",
    params:
        config=CONFIG_FILE,
        seed=take_seed,
        frac=SYN["rod_perturbation_frac"],
        noise=SYN["noise_mm"],
        version=SYN["format_version"],
        units=SYN["units"],
        cfg_hash=TAKE_HASH,
        code=CODE,
    shell:
        "flycast make-trial --config {params.config:q} --take {wildcards.trial}"
        " --trajectory {input.trajectory:q} --seed {params.seed}"
        " --perturbation-frac {params.frac} --noise-mm {params.noise}"
        " --format-version {params.version} --units {params.units}"
        " --out {output.csv:q} > {log:q} 2>&1"
