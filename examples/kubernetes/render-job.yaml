# A Caustica render split over a Kubernetes indexed Job, then merged.
#
#   kubectl apply -f examples/kubernetes/render-job.yaml
#   kubectl wait --for=condition=complete job/caustica-merge --timeout=24h
#
# Both Jobs start at once; the merge Job fails (merge refuses missing or incomplete parts)
# and is retried until every shard's part is complete.
#
# Each pod gets JOB_COMPLETION_INDEX (0 to completions - 1) from Kubernetes; `--shard auto/4`
# takes K from it and N = 4 (keep it equal to `completions`). Parts go to a shared volume
# (a ReadWriteMany claim named caustica-work holding the scene under /work/scene); the merge
# Job combines them into /work/out/image.exr, bit for bit the single-process image. Build the
# image from the repository (`cargo build --release`, copy target/release/caustica into any
# slim Debian image) and set it below.
apiVersion: batch/v1
kind: Job
metadata:
  name: caustica-render
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.com/caustica:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p /work/out &&
              caustica /work/scene/scene.pbrt --quiet --radius-schedule global
              --shard auto/4 --nthreads 2
              --checkpoint /work/out/part-$JOB_COMPLETION_INDEX.exr
              --outfile /work/out/shard-$JOB_COMPLETION_INDEX.exr
          resources:
            requests: { cpu: "2", memory: 2Gi }
          volumeMounts:
            - { name: work, mountPath: /work }
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: caustica-work }
---
apiVersion: batch/v1
kind: Job
metadata:
  name: caustica-merge
spec:
  backoffLimit: 20   # retried until every part is there (merge refuses missing parts)
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: merge
          image: registry.example.com/caustica:latest
          command: ["/bin/sh", "-c"]
          args:
            - caustica merge /work/out/part-*.exr --outfile /work/out/image.exr
          volumeMounts:
            - { name: work, mountPath: /work }
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: caustica-work }
