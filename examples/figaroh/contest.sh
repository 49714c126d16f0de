#!/bin/sh
# The contest of docs/results.md, with one command from the repository:
#
#     sh examples/figaroh/contest.sh
#
# builds the rig, runs contest_ideal.toml and contest_derived.toml (the six-joint arm and its
# laser tracker, rigid and with servo sag, 10 trials each: point, refined, compensated and
# FIGAROH) into results/figaroh_ideal/ and results/figaroh_derived/, and prints each report's
# table and median times. FIGAROH runs with `FIGAROH_PYTHON` (else `python3`). Without the
# toolbox for python3, the built-in methods still run and the figaroh method fails every trial,
# saying why; a FIGAROH_PYTHON that cannot import it is an error.
set -eu
cd "$(dirname "$0")/../.."
python=${FIGAROH_PYTHON:-python3}
if "$python" -c 'import figaroh' 2> /dev/null; then
    installed=yes
    version=$("$python" -c 'import importlib.metadata as m; print(m.version("figaroh"))')
    echo "FIGAROH $version found by $python"
elif [ -n "${FIGAROH_PYTHON:-}" ]; then
    echo "contest.sh: FIGAROH_PYTHON=$FIGAROH_PYTHON cannot import figaroh" \
        "(see examples/figaroh/README.md)" >&2
    exit 1
else
    installed=no
    echo "FIGAROH is not importable by python3: the figaroh method will fail every trial" \
        "(pip install figaroh, or set FIGAROH_PYTHON; see examples/figaroh/README.md)"
fi
status=0
for physics in ideal derived; do
    code=0
    cargo run --release --quiet --bin rig -- scenario "examples/figaroh/contest_$physics.toml" ||
        code=$?
    # Exit 4 says a method failed every trial: expected of figaroh without the toolbox.
    if [ "$code" -ne 0 ] && { [ "$code" -ne 4 ] || [ "$installed" = yes ]; }; then
        status=$code
    fi
done
exit "$status"
