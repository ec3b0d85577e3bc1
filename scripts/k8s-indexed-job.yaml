# rollsweep on Kubernetes: one study as an Indexed Job (one pod per shard), then a merge.
# See docs/cluster.md. The shard mechanism is the same as under Slurm: pod K runs
#   rollsweep run STUDY --out DATA/shard-K --shard K/N --resume
# with K = JOB_COMPLETION_INDEX (0-based, set by Kubernetes for completionMode: Indexed)
# and N = completions. A retried pod resumes its shard from the last complete chunk.
#
#   kubectl create configmap rollsweep-study --from-file=study.toml=studies/paper/table6.toml
#   kubectl apply -f scripts/k8s-indexed-job.yaml -l 'app.kubernetes.io/component in (data,shards)'
#   kubectl wait --for=condition=complete --timeout=24h job/rollsweep-shards
#   # then the merge (Kubernetes has no dependencies between Jobs):
#   kubectl apply -f scripts/k8s-indexed-job.yaml -l app.kubernetes.io/component=merge
#   # the result: merged/{jobs.parquet,cells.parquet,study.json} on the volume, under study/
#
# To change N, change `completions`, `parallelism` and SHARDS together. The image must
# hold the same rollsweep binary for every pod (byte-identical results need one build).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: rollsweep-data
  labels:
    app.kubernetes.io/name: rollsweep
    app.kubernetes.io/component: data
spec:
  # Every pod writes its own shard folder on one shared volume: it must be RWX
  # (NFS, CephFS, EFS, Azure Files, ...).
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 10Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: rollsweep-shards
  labels:
    app.kubernetes.io/name: rollsweep
    app.kubernetes.io/component: shards
spec:
  completionMode: Indexed
  completions: 8            # N shards (= SHARDS below)
  parallelism: 8            # how many run at once
  # Retries per shard (Kubernetes >= 1.29); on older clusters use backoffLimit alone.
  backoffLimitPerIndex: 3
  backoffLimit: 24
  template:
    metadata:
      labels:
        app.kubernetes.io/name: rollsweep
        app.kubernetes.io/component: shards
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.invalid/rollsweep:0.1.0   # any image with rollsweep on PATH
          env:
            - name: SHARDS
              value: "8"
            - name: THREADS       # = the CPU request
              value: "4"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec rollsweep run /study/study.toml
              --out /data/study/shard-$JOB_COMPLETION_INDEX
              --shard $JOB_COMPLETION_INDEX/$SHARDS
              --threads $THREADS --resume
          resources:
            requests: { cpu: "4", memory: 1Gi }
            limits: { cpu: "4", memory: 2Gi }
          volumeMounts:
            - { name: study, mountPath: /study, readOnly: true }
            - { name: data, mountPath: /data }
      volumes:
        - name: study
          configMap: { name: rollsweep-study }
        - name: data
          persistentVolumeClaim: { claimName: rollsweep-data }
---
apiVersion: batch/v1
kind: Job
metadata:
  name: rollsweep-merge
  labels:
    app.kubernetes.io/name: rollsweep
    app.kubernetes.io/component: merge
spec:
  backoffLimit: 2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: rollsweep
        app.kubernetes.io/component: merge
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.invalid/rollsweep:0.1.0
          env:
            - name: SHARDS
              value: "8"
          command: ["/bin/sh", "-c"]
          # merge refuses (exit 2) a missing, duplicate or foreign shard; a half-written
          # merged/ from an earlier attempt is rebuilt.
          args:
            - >-
              test -f /data/study/merged/study.json && exit 0;
              rm -rf /data/study/merged;
              exec rollsweep merge --out /data/study/merged
              $(i=0; while [ $i -lt $SHARDS ]; do echo /data/study/shard-$i; i=$((i+1)); done)
          resources:
            requests: { cpu: "1", memory: 1Gi }
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: rollsweep-data }
