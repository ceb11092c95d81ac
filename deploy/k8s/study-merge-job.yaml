# The merge after every shard of study-indexed-job.yaml completed:
# study.json, study.md, study_convergence.png in /data/study, byte-identical
# to an unsharded study (runs of another config or version are refused).
apiVersion: batch/v1
kind: Job
metadata:
  name: quadtune-study-merge
spec:
  backoffLimit: 1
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
        - name: merge
          image: quadtune:latest
          command: ["quadtune", "study", "--config", "/config/study.toml", "--out", "/data/study",
                    "--merge", "/data/study"]
          env:
            - { name: HOME, value: /tmp }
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
