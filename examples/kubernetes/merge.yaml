# The merge of a scenario's N shards into its report, once the shards' Job is complete
# (docs/scale-out.md). SCENARIO and N as in shards.yaml. The report goes to /work/results/NAME/,
# its JUnit file beside it. Exit 3 (an expectation failed) or 4 (a method succeeded in no trial),
# the report written, fails this Job.
apiVersion: batch/v1
kind: Job
metadata:
  name: rig-fig17-merge
  labels: { app.kubernetes.io/name: rig }
spec:
  backoffLimit: 0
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
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              name=$(basename "$SCENARIO" .toml)
              set -- "/work/shards/$name/N$N"/*
              [ -e "$1" ] || { echo "error: no shards in /work/shards/$name/N$N: run shards.yaml first" >&2; exit 1; }
              exec rig merge "$@" --out "/work/results/$name" --junit "/work/results/$name.xml"
          resources:
            requests: { cpu: "1", memory: 2Gi }
            limits: { memory: 2Gi }
          volumeMounts: [{ name: work, mountPath: /work }]
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: rig-work }
