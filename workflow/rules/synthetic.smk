# The bundled simulator playing the lab (only with an empty raw folder): each take of
# the plan plays its robot file on a rod with its own seeded perturbation and marker
# noise, and is written as a Motive CSV export, as a lab's take would be. One job per
# cast and iteration (the takes of one iteration need the file the iteration before
# designed; one process pays the start-up once for all of them).

if PLAN.synthetic:
    for _g, _takes in enumerate(PLAN.iteration_groups()):

        rule:
            name:
                f"make_takes_{_g}"
            input:
                trajectories=sorted({PLAN.take_trajectory(t) for t in _takes}),
            output:
                csv=[PLAN.take_file(t) for t in _takes],
            log:
                f"logs/make_takes/group_{_g}.log",
            conda:
                "../envs/flycast.yaml"
            params:
                config=CONFIG_FILE,
                takes=shlex.join(PLAN.synthetic_take_args(_takes)),
                frac=SYN["rod_perturbation_frac"],
                noise=SYN["noise_mm"],
                version=SYN["format_version"],
                units=SYN["units"],
                cfg_hash=TAKE_HASH,
                code=CODE,
            shell:
                "flycast pipeline make-takes --config {params.config:q} {params.takes}"
                " --perturbation-frac {params.frac} --noise-mm {params.noise}"
                " --format-version {params.version} --units {params.units}"
                " --out-dir results/synthetic > {log:q} 2>&1"
