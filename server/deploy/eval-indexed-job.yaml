# `studio eval` as a Kubernetes Indexed Job: pod K of the Job runs shard K of N of the
# evaluation (Kubernetes sets JOB_COMPLETION_INDEX to K) and writes its JSON Lines to the
# shared volume; once every index has completed, `studio eval merge /results/shard-*.jsonl`
# prints the report one machine would have printed. README, "Campaigns beyond one machine".
#
#   kubectl apply -f server/deploy/eval-indexed-job.yaml
#
# Keep SHARDS equal to `completions`. EVAL_ARGS is any `studio eval` plan: a suite, or
# `--task T --variants … --trials … --policy …`. A pod that fails is retried (up to
# backoffLimitPerIndex: Kubernetes 1.29 or later; older clusters ignore it and use the Job's
# backoffLimit); its partial file (`….partial.<pid>`) is left and the shard starts afresh, and a
# shard whose file is already whole is not run again (the pod ends at once, successfully).
# Push the image where the cluster pulls from (REGISTRY/ec-studio:TAG) and name it below;
# `studio eval merge` runs wherever the results volume is mounted.
apiVersion: batch/v1
kind: Job
metadata:
  name: ec-studio-eval
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  backoffLimit: 8
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          # An image with the studio built as the README's set-up builds it, run from the
          # repository's root (the tasks and suites are read from ./assets).
          image: ec-studio:latest
          imagePullPolicy: IfNotPresent
          workingDir: /ec-studio
          env:
            - name: SHARDS
              value: "4"
            - name: EVAL_ARGS
              value: "--suite paper --trials 20"
            - name: RESULTS
              value: /results
          command: ["/bin/sh", "-c"]
          args:
            - exec studio eval $EVAL_ARGS --jobs 2 --shard "$JOB_COMPLETION_INDEX/$SHARDS" --out "$RESULTS/shard-$JOB_COMPLETION_INDEX-of-$SHARDS.jsonl"
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          # Any volume every pod can write (a ReadWriteMany claim; or an object-storage bucket
          # mounted by its CSI driver).
          persistentVolumeClaim:
            claimName: ec-studio-results
