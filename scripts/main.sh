#!/usr/bin/env bash
# The main job: emit the flagship effect for every backend into out/, print its instruction
# counts, and render the previews (the sand, looking toward and away from a low sun) into out/.
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

effect=examples/view_dependent_bump.py
.venv/bin/shadeonce emit "$effect" --target all --out out
.venv/bin/shadeonce count "$effect" --target all
.venv/bin/python -m shadeonce.preview --out out
