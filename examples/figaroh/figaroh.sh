#!/bin/sh
# The rig's external command for FIGAROH: runs figaroh_identifier.py (beside this file) with the
# Python that has FIGAROH installed, `FIGAROH_PYTHON` (for example a virtual environment's
# bin/python) or else `python3` on the PATH, as
#
#     sh figaroh.sh DATA URDF OUT
#
# (see README.md beside this file).
set -eu
here=$(dirname "$0")
exec "${FIGAROH_PYTHON:-python3}" "$here/figaroh_identifier.py" "$@"
