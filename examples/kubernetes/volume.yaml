# The volume every rig pod mounts at /work: the scenarios and robots in, the shards and reports
# out. ReadWriteMany, so that the shards on several nodes write to it at once (set the storage
# class to one of your cluster's that offers it: NFS, CephFS, a cloud file store). The pod
# rig-work mounts it too, for kubectl cp in and out (docs/scale-out.md); delete it when done.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: rig-work
  labels: { app.kubernetes.io/name: rig }
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests: { storage: 10Gi }
---
apiVersion: v1
kind: Pod
metadata:
  name: rig-work
  labels: { app.kubernetes.io/name: rig }
spec:
  containers:
    - name: rig
      image: registry.example.com/rig:0.1.0
      command: ["sleep", "infinity"]
      volumeMounts: [{ name: work, mountPath: /work }]
  volumes:
    - name: work
      persistentVolumeClaim: { claimName: rig-work }
