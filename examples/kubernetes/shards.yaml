# The shards of one rig scenario as a Kubernetes indexed Job: pod K runs `rig scenario --shard K/N`.
# Set the Job's name, completions and parallelism, SCENARIO and N (completions = N), the image and
# the claim; docs/scale-out.md gives every command. The scenario, its robot and the outputs live
# on the volume every pod mounts at /work (volume.yaml); each scenario and N has a folder of its
# own, /work/shards/NAME/N<N>/. To run only some shards (after a failure), examples/kubernetes/
# rerun.sh writes this Job with ONLY set; pod i then runs the i-th shard of ONLY.
apiVersion: batch/v1
kind: Job
metadata:
  name: rig-fig17
  labels: { app.kubernetes.io/name: rig }
spec:
  completionMode: Indexed
  completions: 16  # = N
  parallelism: 16
  # A failed shard is retried on its own, twice, while the others go on (Kubernetes 1.29+).
  backoffLimitPerIndex: 2
  podFailurePolicy:
    rules:
      # Exit 2: the command line is wrong, the same for every shard.
      - action: FailJob
        onExitCodes: { containerName: rig, operator: In, values: [2] }
      # Exit 1: the rig refused the scenario or a trial failed; the run is deterministic, so a
      # retry fails the same way.
      - action: FailIndex
        onExitCodes: { containerName: rig, operator: In, values: [1] }
      # A pod evicted or preempted (its shard exits 130 and leaves nothing) does not count.
      - action: Ignore
        onPodConditions: [{ type: DisruptionTarget, status: "True" }]
  template:
    metadata:
      labels: { app.kubernetes.io/name: rig }
    spec:
      restartPolicy: Never
      containers:
        - name: rig
          image: registry.example.com/rig:0.1.0
          env:
            - { name: SCENARIO, value: /work/scenarios/fig17.toml }
            - { name: "N", value: "16" }
            - { name: ONLY, value: "" }
            # --threads follows the CPU request (rounded up to whole CPUs).
            - name: THREADS
              valueFrom: { resourceFieldRef: { containerName: rig, resource: requests.cpu } }
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              K=$JOB_COMPLETION_INDEX
              if [ -n "$ONLY" ]; then
                K=$(echo "$ONLY" | tr , '\n' | while IFS=- read -r a b; do
                  seq "$a" "${b:-$a}"
                done | sed -n "$((JOB_COMPLETION_INDEX + 1))p")
                [ -n "$K" ] || { echo "pod $JOB_COMPLETION_INDEX: ONLY=$ONLY holds fewer shards" >&2; exit 2; }
              fi
              name=$(basename "$SCENARIO" .toml)
              exec rig scenario "$SCENARIO" --shard "$K/$N" --threads "$THREADS" \
                --out "/work/shards/$name/N$N/$K"
          resources:
            requests: { cpu: "1", memory: 1Gi }
            limits: { memory: 1Gi }
          volumeMounts: [{ name: work, mountPath: /work }]
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: rig-work }
