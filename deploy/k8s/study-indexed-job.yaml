# A sharded quadtune study on Kubernetes: an Indexed Job of 3 shards
# (`study --shard auto --shards 3` reads JOB_COMPLETION_INDEX) writing runs
# into one shared volume, then a merge Job. Apply the Job, wait for it,
# then apply the merge:
#   kubectl apply -f study-indexed-job.yaml          # ConfigMap, PVC, shards
#   kubectl wait --for=condition=complete job/quadtune-study --timeout=6h
#   kubectl apply -f study-merge-job.yaml
# The image is yours: any image with the quadtune binary at /usr/local/bin
# (e.g. built FROM debian:bookworm-slim with mesa-vulkan-drivers for the GPU
# path, or none for the CPU). Containers run as a non-root user with a
# read-only root file system; they write only to the volume.
apiVersion: v1
kind: ConfigMap
metadata:
  name: quadtune-study-config
data:
  study.toml: |
    [study]
    seeds = 5
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: quadtune-study
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: quadtune-study
spec:
  completionMode: Indexed
  completions: 3
  parallelism: 3
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: { type: RuntimeDefault }
      containers:
        - name: shard
          image: quadtune:latest
          command: ["quadtune", "study", "--config", "/config/study.toml", "--out", "/data/study",
                    "--device", "cpu", "--shard", "auto", "--shards", "3"]
          env:
            - { name: HOME, value: /tmp }
          resources:
            requests: { cpu: "2", memory: 2Gi }
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: ["ALL"] }
          volumeMounts:
            - { name: data, mountPath: /data }
            - { name: config, mountPath: /config, readOnly: true }
            - { name: tmp, mountPath: /tmp }
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: quadtune-study }
        - name: config
          configMap: { name: quadtune-study-config }
        - name: tmp
          emptyDir: {}
