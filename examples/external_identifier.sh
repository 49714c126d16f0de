#!/bin/sh
# An external identifier for `rig scenario`, to copy and adapt. The rig calls it once per trial,
# in a fresh directory, as
#
#     sh external_identifier.sh DATA URDF OUT
#
# DATA is the trial's measurement file (the CSV `rig identify` reads, see docs/guide/measurement-file.md), URDF the
# nominal robot, OUT an empty directory. It must write OUT/calibrated.urdf: the identified
# robot, its root the measurement frame, its links and joints named as in the nominal. A
# non-zero exit, a timeout or an unreadable URDF is a failed trial, with the last lines this
# script wrote to its standard error as the reason.
#
# This one hands the data to the rig's own point method (`RIG` names the rig binary, `METHOD`
# the method) and gives back its calibrated robot in the measurement frame
# (calibrated_measurement_frame.urdf; rig identify's calibrated.urdf is in the robot's base
# frame); put your identifier in its place.
#
# With a scenario's [couplings], DATA's joint values are the controller's, and its first lines
# state each coupling ("# coupling: elbow = elbow + shoulder_lift"); they are handed to rig
# identify as --couple, which maps the values to the URDF's.
set -eu
data=$1
urdf=$2
out=$3
couple=$(sed -n 's/^# coupling: //p' "$data" | tr -d ' ' | sed 's/^/--couple=/')
# $couple is split on purpose: one --couple=NAME=EXPR word per coupling, none without.
# shellcheck disable=SC2086
"${RIG:-rig}" identify --urdf "$urdf" --data "$data" --out "$out/rig" --method "${METHOD:-point}" $couple > /dev/null
mv "$out/rig/calibrated_measurement_frame.urdf" "$out/calibrated.urdf"
