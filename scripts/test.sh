#!/usr/bin/env bash
# The whole test suite, after the same set-up as the main job. Extra arguments go to pytest.
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

status=0
.venv/bin/python -m pytest tests/ "$@" </dev/null || status=$?
if ((status == 5)); then
    echo "shadeonce tests: pytest collected no tests; that is a failure, not a pass" >&2
fi
exit "$status"
