# The software of every rule (`snakemake --sdm conda`): Python and this package,
# installed from the repository (`-e ../..` is the repository root, seen from this
# file and from the copy Snakemake makes in .snakemake/conda/), with the dependencies
# pyproject.toml pins. Without --sdm conda the rules run in the active environment.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python =3.11
  - pip
  - pip:
      - -e ../..
