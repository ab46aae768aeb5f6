# The paper's sweep as a Kubernetes Indexed Job: one pod per shard, each writing its own
# database to a shared volume; then a Job that merges them, applied once the shards are done:
#   kubectl apply -f examples/cluster/kubernetes.yaml -l step=shards
#   kubectl wait --for=condition=complete job/origami-crawl-sweep --timeout=2h
#   kubectl apply -f examples/cluster/kubernetes.yaml -l step=merge
# The image is any that holds the built binary at /usr/local/bin/origami-crawl (for example a
# multi-stage build of this repository). A pod that is evicted resumes its shard when the Job
# restarts it: `sweep` stores each chunk with its completion mark in one transaction.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: origami-crawl-sweep
  labels: {app: origami-crawl, step: shards}
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 2Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: origami-crawl-sweep
  labels: {app: origami-crawl, step: shards}
spec:
  completionMode: Indexed
  completions: 8        # the number of shards
  parallelism: 8
  backoffLimit: 16      # a restarted pod resumes its shard
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: sweep
          image: origami-crawl:latest
          command: ["/bin/sh", "-c"]
          # JOB_COMPLETION_INDEX counts from 0; shards count from 1.
          args:
            - origami-crawl sweep --shard $((JOB_COMPLETION_INDEX + 1))/8 --threads 4 --db /data/shard-$((JOB_COMPLETION_INDEX + 1)).db
          resources:
            requests: {cpu: "4", memory: 1Gi}
            limits: {memory: 2Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: origami-crawl-sweep}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: origami-crawl-merge
  labels: {app: origami-crawl, step: merge}
spec:
  backoffLimit: 4
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: merge
          image: origami-crawl:latest
          command: ["/bin/sh", "-c"]
          args:
            - origami-crawl merge /data/shard-1.db /data/shard-2.db /data/shard-3.db /data/shard-4.db /data/shard-5.db /data/shard-6.db /data/shard-7.db /data/shard-8.db --into /data/sweep.db
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: origami-crawl-sweep}
