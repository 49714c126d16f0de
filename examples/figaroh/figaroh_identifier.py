"""FIGAROH's geometric calibration as an external identifier for the rig.

Runs the calibration toolbox FIGAROH (https://github.com/thanhndv212/figaroh-plus, 1.0.2) on
one trial's measurements: its standard geometric calibration (``full_params``: six placement
errors per joint, reduced to the identifiable ones by FIGAROH's QR base-parameter selection and
its elimination of what the frames absorb), with the base frame unknown (6 parameters) and the
tool point unknown (3, the data being points), one marker, position measurements, an
unweighted least-squares fit. It writes the calibrated robot as OUT/calibrated.urdf, then
checks that URDF against FIGAROH's own predictions.

Called by the rig (through figaroh.sh beside this file), once per trial, in a fresh directory:

    python figaroh_identifier.py DATA URDF OUT

DATA is the rig's measurement file in its long layout (docs/guide/measurement-file.md), URDF
the nominal robot, OUT an empty directory. FIGAROH's inputs (its unified config YAML, its data
CSV, the URDF it loads) and matplotlib's cache are written under OUT/figaroh/.

Frame mapping (docs/guide/identifiers.md, "The frame contract"). FIGAROH predicts a measured
point as wMo * oMee(q) * eeMf: wMo the base frame (``base_*``: the nominal's root link in the
measurement frame, xyz and URDF roll-pitch-yaw), oMee the corrected chain from the root link
to the end link, eeMf the tool point (``pEE*_1``: the measured point in the end link's frame).
FIGAROH's URDF export writes the joint corrections only, so this script adds the other two:
a new root link ``measurement_frame`` on a fixed joint ``measurement_frame_mount`` whose
origin is wMo, and the tool point moved into the origin of the end link's fixed joint, so that
the origin of link ``end`` is the identified measured point.

Licence: FIGAROH is Apache-2.0 (Copyright Thanh Nguyen, CNRS, Toward SAS). This script only
imports it; no FIGAROH code is copied here.
"""

import contextlib
import csv
import logging
import math
import os
import re
import sys
import types
import warnings
import xml.etree.ElementTree as ET

PROG = os.path.basename(sys.argv[0]) or "figaroh_identifier.py"
EXPORT_TOLERANCE_M = 1e-9
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
MOVABLE = {"revolute": ANGLE_UNITS, "continuous": ANGLE_UNITS, "prismatic": LENGTH_UNITS}
# Optional columns of the measurement file that a plain geometric calibration does not use.
IGNORED_PREFIXES = ("cov_", "gravity_", "approach_", "payload_")
IGNORED_COLUMNS = {"qw", "qx", "qy", "qz"}
ROOT_LINK = "measurement_frame"
ROOT_JOINT = "measurement_frame_mount"
# A coupling the rig states on DATA's first lines when its joint values are the controller's.
COUPLING_PREFIX = "# coupling:"
NUMBER = r"\d+(?:\.\d*)?(?:[eE][+-]?\d+)?"


class Refusal(Exception):
    """An expected failure: its message is printed on one line, without a traceback."""


# ── the nominal URDF ──────────────────────────────────────────────


class Urdf:
    """The nominal robot's links and joints, as its XML states them."""

    def __init__(self, path):
        try:
            self.tree = ET.parse(path)
        except (OSError, ET.ParseError) as e:
            raise Refusal(f"{path}: cannot read the URDF: {e}")
        robot = self.tree.getroot()
        if robot.tag != "robot":
            raise Refusal(f"{path}: not a URDF (its root element is <{robot.tag}>, not <robot>)")
        self.links = [link.get("name") for link in robot.findall("link")]
        self.joints = {j.get("name"): j for j in robot.findall("joint")}
        for name, joint in self.joints.items():
            for end in ("parent", "child"):
                if joint.find(end) is None or joint.find(end).get("link") is None:
                    raise Refusal(f"{path}: joint {name!r} has no <{end} link=...>")
        children = {j.find("child").get("link") for j in self.joints.values()}
        roots = [link for link in self.links if link not in children]
        if len(roots) != 1:
            raise Refusal(f"{path}: expected one root link, found {roots}")
        self.root = roots[0]
        if ROOT_LINK in self.links or ROOT_JOINT in self.joints:
            raise Refusal(f"{path}: has a {ROOT_LINK} or {ROOT_JOINT} already, the names of "
                          "the new root and its joint")
        self.movable = {n: j.get("type") for n, j in self.joints.items()
                        if j.get("type") != "fixed"}
        odd = [n for n, t in self.movable.items() if t not in MOVABLE]
        if odd:
            raise Refusal(f"{path}: FIGAROH's calibration takes one-DOF joints; {odd} are not")
        # FIGAROH finds a joint's parameters by substring (`j_name in key`): 'joint1' would
        # take 'joint10''s, which FIGAROH refuses with "Not all parameters are updated"
        nested = [(a, b) for a in self.movable for b in self.movable if a != b and a in b]
        if nested:
            a, b = nested[0]
            raise Refusal(f"{path}: joint {a!r} is part of the name {b!r}: FIGAROH matches "
                          "parameters to joints by substring, so it cannot tell them apart")

    def check_end(self, end):
        """Refuse an end link whose origin cannot take the tool point: it needs a fixed joint."""
        joint = next((j for j in self.joints.values() if j.find("child").get("link") == end), None)
        if joint is None or joint.get("type") != "fixed":
            on = f"the movable joint {joint.get('name')}" if joint is not None else "no joint"
            raise Refusal(f"end {end} hangs on {on}: the tool point needs a fixed joint to go "
                          "into")


# ── the measurement file ──────────────────────────────────────────


def column_roles(header, urdf, path):
    """Map each used column to (kind, name, scale): kind "meta", "joint" or "point"."""
    if "end" not in header and any(re.fullmatch(r".+_[xyz](_mm|_m)?", c) for c in header):
        raise Refusal(f"{path}: the wide layout (END_x, END_y, END_z columns) is not read: give "
                      "one row per point, with an end column (rig synth --layout long)")
    roles, seen = {}, {}
    for col in header:
        name, _, unit = col.rpartition("_")
        if col in ("group", "sample", "end"):
            role = ("meta", col, 1.0)
        elif col in urdf.movable:
            role = ("joint", col, 1.0)
        elif col in ("x", "y", "z"):
            role = ("point", col, 1.0)
        elif name in urdf.movable:
            units = MOVABLE[urdf.movable[name]]
            if unit not in units:
                raise Refusal(f"{path}: column {col}: a {urdf.movable[name]} joint takes "
                              f"{' or '.join(name + '_' + u for u in units)}")
            role = ("joint", name, units[unit])
        elif name in ("x", "y", "z") and unit in LENGTH_UNITS:
            role = ("point", name, LENGTH_UNITS[unit])
        elif col in IGNORED_COLUMNS or col.startswith(IGNORED_PREFIXES):
            continue
        else:
            raise Refusal(f"{path}: unknown column {col!r} (not a movable joint of the URDF, "
                          "nor a column of the long layout)")
        if role[1] in seen:
            raise Refusal(f"{path}: {role[1]} is given twice, by {seen[role[1]]} and {col}")
        seen[role[1]] = col
        roles[col] = role
    required = ("group", "sample", "end", "x", "y", "z", *urdf.movable)
    missing = [c for c in required if c not in seen]
    if missing:
        raise Refusal(f"{path}: missing columns {missing}")
    return roles


def parse_coupling(text, movable, where):
    """One coupling as the rig writes it, `NAME = EXPR`: (NAME, {joint: coefficient}).

    EXPR is `[+|-][COEF*]JOINT` terms (or `JOINT*COEF`), as docs/guide/measurement-file.md's
    couplings; joints are matched by name, the longest first.
    """
    name, _, expr = (part.strip() for part in text.partition("="))
    s, terms, i = expr.replace(" ", ""), {}, 0
    names = sorted(movable, key=len, reverse=True)
    while i < len(s):
        coef = 1.0
        if s[i] in "+-":
            coef, i = (-1.0 if s[i] == "-" else 1.0), i + 1
        elif i > 0:
            raise Refusal(f"{where}: coupling {text!r}: expected + or - at {s[i:]!r}")
        coefficient = re.compile(NUMBER + r"\*").match(s, i)
        if coefficient:
            coef, i = coef * float(coefficient.group()[:-1]), coefficient.end()
        joint = next((n for n in names if s.startswith(n, i)), None)
        if joint is None or joint in terms:
            raise Refusal(f"{where}: coupling {text!r}: {s[i:]!r} does not start with a movable "
                          "joint named once")
        i += len(joint)
        factor = re.compile(r"\*(" + NUMBER + ")").match(s, i)
        if factor:
            coef, i = coef * float(factor.group(1)), factor.end()
        terms[joint] = coef
    if name not in movable or not terms:
        raise Refusal(f"{where}: coupling {text!r}: not NAME = EXPR of the URDF's movable joints")
    return name, terms


def apply_couplings(joints, couplings):
    """The URDF's joint values from the file's (the controller's), through the couplings."""
    urdf = dict(joints)
    for name, terms in couplings:
        urdf[name] = [sum(c * joints[j][i] for j, c in terms.items())
                      for i in range(len(joints[name]))]
    return urdf


def read_measurements(path, urdf):
    """The calibration rows of DATA: (end link, {joint: values}, points), in SI units, the
    joint values the URDF's (through the couplings DATA states, when it states any)."""
    try:
        # utf-8-sig drops a byte-order mark; a byte that is not UTF-8 (in a comment, say) is
        # kept as U+FFFD, and refused where a number should be
        with open(path, newline="", encoding="utf-8-sig", errors="replace") as f:
            numbered = list(enumerate(f, 1))
    except OSError as e:
        raise Refusal(f"{path}: cannot read: {e}")
    couplings = [parse_coupling(line[len(COUPLING_PREFIX):].strip(), urdf.movable,
                                f"{path}:{i}")
                 for i, line in numbered if line.startswith(COUPLING_PREFIX)]
    lines = [(i, line) for i, line in numbered if not line.startswith("#")]
    rows = list(zip((i for i, _ in lines), csv.reader(line for _, line in lines)))
    if not rows:
        raise Refusal(f"{path}: no header line")
    header = [c.strip() for c in rows[0][1]]
    roles = column_roles(header, urdf, path)
    ends, joints, points = set(), {n: [] for n in urdf.movable}, []
    for number, cells in rows[1:]:
        if not cells:  # a blank line
            continue
        if len(cells) != len(header):
            raise Refusal(f"{path}:{number}: {len(cells)} cells for {len(header)} columns")
        row = dict(zip(header, (c.strip() for c in cells)))
        if row["group"] == "test":  # held-out rows are not fitted (the rig withholds them anyway)
            continue
        ends.add(row["end"])
        point = {}
        for col, (kind, name, scale) in roles.items():
            if kind == "meta":
                continue
            try:
                value = float(row[col]) * scale
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise Refusal(f"{path}:{number}: column {col}: {row[col]!r} is not a finite "
                              "number")
            if kind == "joint":
                joints[name].append(value)
            else:
                point[name] = value
        points.append([point["x"], point["y"], point["z"]])
    if not points:
        raise Refusal(f"{path} has no calibration rows")
    if len(ends) != 1:
        raise Refusal(f"FIGAROH's geometric calibration takes one measured end; {path} has "
                      f"{len(ends)} ({', '.join(sorted(ends))})")
    end = ends.pop()
    if end not in urdf.links:
        raise Refusal(f"{path}: end {end!r} is not a link of the URDF")
    return end, apply_couplings(joints, couplings), points


# ── FIGAROH's inputs ──────────────────────────────────────────────


def write_figaroh_urdf(urdf, path):
    """The nominal robot as FIGAROH loads it: kinematics only, continuous joints as revolute.

    Pinocchio gives a continuous joint two configuration entries (cos, sin); FIGAROH's data
    loader writes one value per joint (at its idx_q), so it would read the angle as a cosine.
    A revolute joint with the same origin and axis, and limits wide enough, has the same
    kinematics. Visuals and collisions are dropped, so no mesh needs to be found.
    """
    tree = ET.ElementTree(ET.fromstring(ET.tostring(urdf.tree.getroot())))
    for link in tree.getroot().findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for joint in tree.getroot().findall("joint"):
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", repr(-4 * math.pi))
            limit.set("upper", repr(4 * math.pi))
    tree.write(path, xml_declaration=True, encoding="utf-8")


def write_figaroh_data(joints, points, path):
    """FIGAROH's data CSV: one column per joint and x1, y1, z1 (marker 1), SI units."""
    with open(path, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow([*joints, "x1", "y1", "z1"])
        for i, point in enumerate(points):
            out.writerow([repr(v) for v in (*(joints[n][i] for n in joints), *point)])


def write_figaroh_config(yaml, robot_name, root, end, data_csv, n_samples, path):
    """FIGAROH's unified config (figaroh/calibration/config.py reads the calibration task)."""
    config = {
        "robot": {"name": robot_name},
        "tasks": {
            "calibration": {
                "enabled": True,
                "type": "kinematic_calibration",
                "parameters": {
                    "calibration_level": "full_params",  # six placement errors per joint
                    "include_non_geometric": False,
                    "outlier_threshold": None,  # every row is fitted, none dropped as outlier
                },
                "kinematics": {"base_frame": root, "tool_frame": end},
                "measurements": {
                    "markers": [{"name": end, "measurable_dof": [True] * 3 + [False] * 3}],
                    # unused by the calibration; given, FIGAROH does not warn of their absence
                    "poses": {"base_pose": [0.0] * 6, "tool_pose": [0.0] * 6},
                },
                "data": {"source_file": data_csv, "number_of_samples": n_samples},
            }
        },
    }
    with open(path, "w") as f:
        yaml.safe_dump(config, f, sort_keys=False)


# ── FIGAROH ───────────────────────────────────────────────────────


def import_figaroh(work):
    """FIGAROH and its dependencies, matplotlib headless with its cache under ``work``."""
    os.environ["MPLBACKEND"] = "Agg"
    os.environ.setdefault("MPLCONFIGDIR", os.path.join(work, "matplotlib"))
    # pinocchio and ndcurves both register a converter; the duplicate is harmless
    warnings.filterwarnings("ignore", message="to-Python converter", category=RuntimeWarning)
    try:
        import numpy
        import pinocchio
        import yaml
        from figaroh.calibration.base_calibration import BaseCalibration
        from figaroh.calibration.calibration_tools import calc_updated_fkm
        from figaroh.tools.load_robot import load_robot
        from figaroh.tools.urdf_exporter import export_urdf
    except ImportError as e:
        raise Refusal(f"FIGAROH is not installed for {sys.executable}: pip install figaroh ({e})")

    class PointCalibration(BaseCalibration):
        """FIGAROH's calibration of measured points: unweighted position residuals (m)."""

        def cost_function(self, var):
            # for position-only data, what _compute_logmap_residuals(position_frame="world")
            # returns: estimated minus measured, in the measurement frame
            predicted = calc_updated_fkm(self.model, self.data, var, self.q_measured,
                                         self.calib_config)
            return predicted - self.PEE_measured

    return types.SimpleNamespace(np=numpy, pin=pinocchio, yaml=yaml, load_robot=load_robot,
                                 Calibration=PointCalibration, export_urdf=export_urdf)


def run_figaroh(figaroh, urdf_path, config_path, nominal_path, calibrated_path):
    """FIGAROH's calibration, solved and exported into the nominal URDF, joint corrections only.

    The config and data are read, the parameters selected, the LM fit done, and the joint
    corrections (FIGAROH's lift of the fitted base parameters) written by its URDF exporter.
    """
    robot = figaroh.load_robot(urdf_path, load_by_urdf=True)
    calibrator = figaroh.Calibration(robot, config_path)
    # the unified config has no key for these; FIGAROH's examples set them so (UR10, TIAGo)
    calibrator.calib_config["known_baseframe"] = False
    calibrator.calib_config["known_tipframe"] = False
    calibrator.initialize()  # reads the CSV, QR base parameters, drops frame-absorbed ones
    calibrator.solve(method="lm", enable_logging=False, plotting=False)
    if calibrator.STATUS != "CALIBRATED":
        raise Refusal(f"FIGAROH's fit did not converge: {calibrator.LM_result.message}")
    figaroh.export_urdf(nominal_path, calibrator.joint_corrections(), output_path=calibrated_path)
    return calibrator


# ── the export ────────────────────────────────────────────────────


def set_origin(joint, xyz, rpy):
    """Write a joint's <origin> with every digit (FK to 1e-9 m needs more than 6)."""
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
    origin.set("rpy", " ".join(repr(float(v)) for v in rpy))


def place_in_measurement_frame(figaroh, calibrator, urdf, end, path):
    """Give FIGAROH's URDF the frame contract: the base placement and the tool point.

    FIGAROH's export_urdf writes the joint corrections and, by design, not the metrology
    frames (base_*, pEE*), which describe the setup; the rig's contract wants both in the
    URDF, so they are added here, exactly as calc_updated_fkm composes them.
    """
    frames = calibrator.metrology_frames()
    base = [frames[f"base_{k}"] for k in ("px", "py", "pz", "phix", "phiy", "phiz")]
    tool = figaroh.np.array([frames[f"pEE{k}_1"] for k in "xyz"])
    tree = ET.parse(path)
    robot = tree.getroot()
    # the new root, placed where FIGAROH's wMo places the nominal's root link
    mount = ET.Element("joint", name=ROOT_JOINT, type="fixed")
    ET.SubElement(mount, "parent", link=ROOT_LINK)
    ET.SubElement(mount, "child", link=urdf.root)
    set_origin(mount, base[:3], base[3:])  # cartesian_to_SE3: xyz and URDF roll-pitch-yaw
    link = ET.Element("link", name=ROOT_LINK)
    link.tail = mount.tail = "\n  "
    robot[0:0] = [link, mount]
    # the tool point is in the end link's frame: origin <- origin * translation(tool)
    end_joint = next(j for j in robot.findall("joint") if j.find("child").get("link") == end)
    origin = end_joint.find("origin")
    stated = origin.attrib if origin is not None else {}
    xyz, rpy = (figaroh.np.array(stated.get(k, "0 0 0").split(), dtype=float)
                for k in ("xyz", "rpy"))
    set_origin(end_joint, xyz + figaroh.pin.rpy.rpyToMatrix(rpy) @ tool, rpy)
    tree.write(path, xml_declaration=True, encoding="utf-8")


def configuration(pin, model, joints, i):
    """The i-th configuration of DATA as a Pinocchio q (a continuous joint is cos, sin)."""
    q = pin.neutral(model)
    for joint, name in zip(model.joints[1:], model.names[1:]):
        value = joints[name][i]
        if joint.nq == 2:
            q[joint.idx_q:joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            q[joint.idx_q] = value
    return q


def export_check(figaroh, calibrator, joints, end, path):
    """Largest distance between calibrated.urdf's end origins and FIGAROH's predictions."""
    np, pin = figaroh.np, figaroh.pin
    predicted = calibrator.get_pose_from_measure(calibrator.var_).reshape(3, -1).T
    model = pin.buildModelFromUrdf(path)
    data = model.createData()
    frame = model.getFrameId(end, pin.FrameType.BODY)
    worst = 0.0
    for i, expected in enumerate(predicted):
        pin.framesForwardKinematics(model, data, configuration(pin, model, joints, i))
        worst = max(worst, float(np.linalg.norm(data.oMf[frame].translation - expected)))
    return len(predicted), worst


# ── main ──────────────────────────────────────────────────────────


def run(data_path, urdf_path, out):
    """One trial: DATA read, FIGAROH run, calibrated.urdf written and checked, results printed."""
    urdf = Urdf(urdf_path)
    end, joints, points = read_measurements(data_path, urdf)
    urdf.check_end(end)
    work = os.path.join(os.path.abspath(out), "figaroh")
    try:
        os.makedirs(work, exist_ok=True)
    except OSError as e:
        raise Refusal(f"{out}: cannot make the folder for FIGAROH's inputs: {e}")
    figaroh = import_figaroh(work)
    files = {k: os.path.join(work, k) for k in ("robot.urdf", "data.csv", "config.yaml")}
    write_figaroh_urdf(urdf, files["robot.urdf"])
    write_figaroh_data(joints, points, files["data.csv"])
    write_figaroh_config(figaroh.yaml, urdf.tree.getroot().get("name", "robot"), urdf.root, end,
                         files["data.csv"], len(points), files["config.yaml"])
    calibrated = os.path.join(out, "calibrated.urdf")
    # FIGAROH prints its quality report on stdout: it goes to stderr, stdout is for the results
    with contextlib.redirect_stdout(sys.stderr):
        try:
            calibrator = run_figaroh(figaroh, files["robot.urdf"], files["config.yaml"],
                                     urdf_path, calibrated)
        except Refusal:
            raise
        except Exception as e:  # FIGAROH's errors: its message is the reason
            raise Refusal(f"FIGAROH failed: {type(e).__name__}: {e}")
    place_in_measurement_frame(figaroh, calibrator, urdf, end, calibrated)
    absorbed = calibrator.calib_config.get("absorbed_param_name") or []
    print(f"{PROG}: parameters identified: {', '.join(calibrator.calib_config['param_name'])}; "
          f"dropped as absorbed by the frames: {', '.join(absorbed) or 'none'}", file=sys.stderr)
    n, worst = export_check(figaroh, calibrator, joints, end, calibrated)
    if not worst <= EXPORT_TOLERANCE_M:
        raise Refusal(f"export check failed: {calibrated} misses FIGAROH's predictions by up "
                      f"to {worst:.3g} m (tolerance {EXPORT_TOLERANCE_M:g} m) over {n} "
                      "configurations")
    print(f"FIGAROH fit: RMS residual {calibrator.evaluation_metrics['rmse'] * 1e3:.4g} mm over "
          f"{n} points, {len(calibrator.var_)} parameters identified")
    print(f"export check: calibrated.urdf reproduces FIGAROH's predictions at {n} configurations "
          f"to within {worst:.3g} m (max)")


def main(argv):
    if len(argv) != 4:
        print(f"usage: {PROG} DATA URDF OUT", file=sys.stderr)
        return 2
    # FIGAROH's warnings, if any, go to stderr with the rest of its output
    logging.basicConfig(stream=sys.stderr, level=logging.WARNING,
                        format=f"{PROG}: %(name)s: %(message)s")
    try:
        run(*argv[1:])
    except Refusal as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
