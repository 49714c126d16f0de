#!/usr/bin/env python3
"""The Kubernetes manifests of examples/kubernetes, checked and their pods run here (issue 30).

Usage: kubernetes_pods.py REPO RIG TMP [VALIDATOR]

1. Edits shards.yaml and merge.yaml as docs/scale-out.md tells a user to (the Jobs' names,
   SCENARIO, N, completions, parallelism), each edit on a line that must be there exactly once.
2. Checks every manifest against the schema of Kubernetes 1.29 and 1.37 with VALIDATOR
   (kubernetes-validate --strict), where given, and against what the schema cannot say: the
   indexed Job runs N shards, its failure policy names the rig's container and exit codes with
   actions Kubernetes knows, the Jobs mount volume.yaml's claim at /work with one image.
3. Runs each pod's own command on this machine, as the kubelet would (its env, its
   JOB_COMPLETION_INDEX, THREADS from its CPU request), with /work a folder in TMP: a 3-shard
   scenario whose shard 1 fails, the merge that then refuses, rerun.sh's Job for shard 1, and the
   merge again, which must be byte-identical to the single run.
"""
import math
import os
import re
import shutil
import subprocess
import sys

import yaml

EXIT_ERROR, EXIT_USAGE = 1, 2  # the rig's exit codes (src/bin/rig/main.rs)
ACTIONS = {"FailJob", "FailIndex", "Ignore", "Count"}


def fail(message):
    sys.exit(f"kubernetes test FAILED: {message}")


def edit(text, replacements, what):
    """Applies (old line, new line) pairs, each old line found exactly once."""
    for old, new in replacements:
        count = len(re.findall(rf"^{re.escape(old)}$", text, flags=re.M))
        if count != 1:
            fail(f"{what}: the line '{old}' the docs tell a user to edit is there {count} times")
        text = re.sub(rf"^{re.escape(old)}$", new, text, flags=re.M)
    return text


def container(job):
    containers = job["spec"]["template"]["spec"]["containers"]
    if len(containers) != 1 or containers[0]["name"] != "rig":
        fail(f"job {job['metadata']}: one container named rig expected")
    return containers[0]


def env_of(job):
    return {e["name"]: e.get("value") for e in container(job)["env"]}


def validate(validator, path, text):
    """The schema check; kubernetes-validate needs a metadata.name, so a generateName stands in."""
    if validator is None:
        return
    checked = path + ".validated"
    with open(checked, "w") as f:
        f.write(re.sub(r"^  generateName: (.*)-$", r"  name: \1-xxxxx", text, flags=re.M))
    for version in ("1.29.0", "1.37.0"):
        run = subprocess.run([validator, "--strict", "--quiet", "-k", version, checked],
                             capture_output=True, text=True)
        if run.returncode != 0:
            fail(f"{path} against Kubernetes {version}: {run.stdout}{run.stderr}")


def check_structure(shards, merge, volume):
    """What the schema cannot say."""
    spec = shards["spec"]
    n = int(env_of(shards)["N"])
    if spec["completionMode"] != "Indexed" or spec["completions"] != n or spec["parallelism"] != n:
        fail(f"shards Job: Indexed with completions = parallelism = N = {n} expected")
    if env_of(merge)["N"] != env_of(shards)["N"] or env_of(merge)["SCENARIO"] != env_of(shards)["SCENARIO"]:
        fail("merge and shards Jobs name different SCENARIO or N")
    if merge["spec"]["backoffLimit"] != 0:
        fail("merge Job: backoffLimit 0 expected (a merge that fails fails the same way again)")
    codes = {}
    for rule in spec["podFailurePolicy"]["rules"]:
        if rule["action"] not in ACTIONS:
            fail(f"podFailurePolicy action {rule['action']} is not one Kubernetes knows")
        on = rule.get("onExitCodes")
        if on:
            if on["containerName"] != "rig":
                fail("podFailurePolicy names another container than rig")
            for code in on["values"]:
                codes[code] = rule["action"]
    if codes != {EXIT_USAGE: "FailJob", EXIT_ERROR: "FailIndex"}:
        fail(f"podFailurePolicy's exit codes {codes} are not the rig's 2 (usage) and 1 (error)")
    claim = volume[0]["metadata"]["name"]
    images = {volume[1]["spec"]["containers"][0]["image"]}
    for job in (shards, merge, volume[1]):
        pod = job["spec"] if job["kind"] == "Pod" else job["spec"]["template"]["spec"]
        if job["kind"] == "Job" and pod["restartPolicy"] != "Never":
            fail("a Job's pods must not restart in place (restartPolicy Never)")
        mounts = pod["containers"][0]["volumeMounts"]
        if mounts != [{"name": "work", "mountPath": "/work"}] or \
                pod["volumes"] != [{"name": "work", "persistentVolumeClaim": {"claimName": claim}}]:
            fail(f"{job['metadata']}: the claim {claim} mounted at /work expected")
        images.add(pod["containers"][0]["image"])
    if len(images) != 1:
        fail(f"the manifests name different images: {images}")


def policy_action(job, code):
    for rule in job["spec"]["podFailurePolicy"]["rules"]:
        on = rule.get("onExitCodes")
        if on and (code in on["values"]) == (on["operator"] == "In"):
            return rule["action"]
    return "Count"


def run_pod(job, index, work, rig):
    """The pod's command with its env, /work being `work`; returns (exit code, its output)."""
    c = container(job)
    env = {"PATH": f"{os.path.dirname(rig)}:/usr/bin:/bin"}
    for e in c["env"]:
        if "value" in e:
            env[e["name"]] = e["value"].replace("/work", work)
        else:
            ref = e["valueFrom"]["resourceFieldRef"]
            env[e["name"]] = str(math.ceil(float(c["resources"]["requests"][ref["resource"].split(".")[1]])))
    if job["spec"].get("completionMode") == "Indexed":
        env["JOB_COMPLETION_INDEX"] = str(index)
    command = c["command"] + [a.replace("/work", work) for a in c["args"]]
    run = subprocess.run(command, env=env, capture_output=True, text=True, timeout=600)
    return run.returncode, run.stdout + run.stderr


def main():
    repo, rig, tmp = sys.argv[1:4]
    validator = sys.argv[4] if len(sys.argv) > 4 else None
    here = os.path.join(repo, "examples", "kubernetes")
    read = lambda name: open(os.path.join(here, name)).read()
    for name in ("shards.yaml", "merge.yaml", "volume.yaml"):
        validate(validator, os.path.join(tmp, name), read(name))
    volume = list(yaml.safe_load_all(read("volume.yaml")))
    check_structure(yaml.safe_load(read("shards.yaml")), yaml.safe_load(read("merge.yaml")), volume)

    # A user's edit for a 3-shard run of a small scenario.
    common = [("            - { name: SCENARIO, value: /work/scenarios/fig17.toml }",
               "            - { name: SCENARIO, value: /work/scenarios/small.toml }"),
              ('            - { name: "N", value: "16" }', '            - { name: "N", value: "3" }')]
    shards_text = edit(read("shards.yaml"), common + [
        ("  name: rig-fig17", "  name: rig-small"),
        ("  completions: 16  # = N", "  completions: 3  # = N"),
        ("  parallelism: 16", "  parallelism: 3")], "shards.yaml")
    merge_text = edit(read("merge.yaml"), common + [("  name: rig-fig17-merge", "  name: rig-small-merge")],
                      "merge.yaml")
    shards_path = os.path.join(tmp, "shards-small.yaml")
    with open(shards_path, "w") as f:
        f.write(shards_text)
    validate(validator, shards_path, shards_text)
    validate(validator, os.path.join(tmp, "merge-small.yaml"), merge_text)
    shards, merge = yaml.safe_load(shards_text), yaml.safe_load(merge_text)
    check_structure(shards, merge, volume)

    # The volume: scenarios/ and urdf/ copied in, as the docs' kubectl cp does.
    work = os.path.join(tmp, "work")
    os.makedirs(os.path.join(work, "scenarios"))
    shutil.copytree(os.path.join(repo, "urdf"), os.path.join(work, "urdf"))
    scenario = read("../../scenarios/ideal.toml")
    scenario = edit(scenario, [("trials = 3", "trials = 6"), ('name = "ideal"', 'name = "small"')], "ideal.toml")
    with open(os.path.join(work, "scenarios", "small.toml"), "w") as f:
        f.write(scenario)
    single = os.path.join(tmp, "single")
    subprocess.run([rig, "scenario", os.path.join(work, "scenarios", "small.toml"), "--out", single],
                   check=True, capture_output=True)

    # A merge applied before any shard ran says so.
    code, err = run_pod(merge, 0, work, rig)
    if code != EXIT_ERROR or "no shards in" not in err:
        fail(f"the merge before the shards exited {code}: {err}")
    # Shard 1 fails (a file where its folder goes): its index fails, the others complete.
    os.makedirs(os.path.join(work, "shards", "small", "N3"))
    blocker = os.path.join(work, "shards", "small", "N3", "1")
    open(blocker, "w").close()
    for k in range(3):
        code, err = run_pod(shards, k, work, rig)
        if (code != 0) != (k == 1):
            fail(f"shard pod {k} exited {code}: {err}")
        if k == 1 and policy_action(shards, code) != "FailIndex":
            fail(f"a failed shard (exit {code}) is met by {policy_action(shards, code)}, not FailIndex")
    os.remove(blocker)
    code, err = run_pod(merge, 0, work, rig)
    if code != EXIT_ERROR or "shard 1 of 3 is missing" not in err:
        fail(f"the merge without shard 1 exited {code}: {err}")
    if os.path.exists(os.path.join(work, "results", "small")):
        fail("the merge wrote a report without shard 1")

    # The recovery: rerun.sh's Job for shard 1, then the merge again.
    rerun_text = subprocess.run([os.path.join(here, "rerun.sh"), "1", shards_path], check=True,
                                capture_output=True, text=True).stdout
    validate(validator, os.path.join(tmp, "rerun.yaml"), rerun_text)
    rerun = yaml.safe_load(rerun_text)
    if rerun["metadata"].get("generateName") != "rig-small-rerun-" or rerun["spec"]["completions"] != 1:
        fail(f"rerun.sh wrote {rerun['metadata']} with {rerun['spec']['completions']} completions")
    code, err = run_pod(rerun, 0, work, rig)
    if code != 0 or not os.path.isfile(os.path.join(blocker, "shard.json")):
        fail(f"the re-run of shard 1 exited {code}: {err}")
    code, err = run_pod(merge, 0, work, rig)
    if code != 0:
        fail(f"the merge after the recovery exited {code}: {err}")
    diff = subprocess.run(["diff", "-r", "-x", "timings.csv", "-x", "timings.json", single, os.path.join(work, "results", "small")],
                          capture_output=True, text=True)
    if diff.returncode != 0:
        fail(f"the merged report differs from the single run: {diff.stdout[:400]}")
    # A longer list: rerun.sh's pods run the shards listed, in order, and the merge still holds.
    listed = yaml.safe_load(subprocess.run([os.path.join(here, "rerun.sh"), "1-2,0", shards_path],
                                           check=True, capture_output=True, text=True).stdout)
    for index, k in enumerate((1, 2, 0)):
        code, out = run_pod(listed, index, work, rig)
        if code != 0 or f"shard {k}/3" not in out:
            fail(f"pod {index} of rerun.sh 1-2,0 did not run shard {k}: exit {code}, {out}")
    if run_pod(listed, 3, work, rig)[0] != EXIT_USAGE:
        fail("a pod beyond the shards listed in ONLY did not refuse")
    code, out = run_pod(merge, 0, work, rig)
    diff = subprocess.run(["diff", "-r", "-x", "timings.csv", "-x", "timings.json", single, os.path.join(work, "results", "small")], capture_output=True)
    if code != 0 or diff.returncode != 0:
        fail(f"the merge after re-running shards 1-2,0 exited {code} or differs: {out}")

if __name__ == "__main__":
    main()
