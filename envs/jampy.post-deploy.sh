#!/usr/bin/env bash
# Run by Snakemake inside the new conda environment, in the workflow's working directory.
set -euo pipefail
pip install --no-deps -e "$PWD"
