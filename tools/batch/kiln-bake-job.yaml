# A kiln bake shared out over Kubernetes: an Indexed Job whose pod I bakes shard I of N
# (kiln bake --shard I/N) into a shared volume, then a Job that merges the N shards into the
# bake one machine would give, bit for bit. Needs Kubernetes 1.24 or later (Indexed Jobs and
# suspend are stable there).
#
# What is in this file:
#   kiln-shared  a PersistentVolumeClaim, ReadWriteMany: the shards' pods may run on
#                different nodes and must all see it (NFS, CephFS, EFS, Filestore, ...)
#   kiln-files   a pod that mounts the volume, to copy the scene in and the bake out
#   kiln-bake    the Indexed Job: N pods, the shards
#   kiln-merge   the merge, a plain Job
# Both Jobs are created suspended, so nothing bakes before the scene is on the volume.
#
# On the volume (mounted at /shared in every pod):
#   /shared/scenes/level.glb         the scene, copied in by hand (step 2)
#   /shared/shards/I/                shard I (shard.json, tiles/)
#   /shared/shards/.I.checkpoint/    shard I's checkpoint while it bakes: a pod that fails
#                                    or is evicted is replaced by one with the same index,
#                                    and --resume bakes only the tiles it had not finished
#   /shared/baked/level/             the merged bake (light maps, scene.glb, report.json)
#
# The image (registry.example.com/kiln:latest is a placeholder) needs the kiln binary on
# PATH and nothing else: a release build (cargo build --release) links only glibc, libm and
# libgcc_s, so a Debian or Ubuntu base of the same glibc or newer will do:
#   FROM debian:bookworm-slim
#   COPY target/release/kiln /usr/local/bin/kiln
#
# Steps:
#   1  kubectl apply -f tools/batch/kiln-bake-job.yaml
#   2  kubectl wait --for=condition=Ready pod/kiln-files
#      kubectl exec kiln-files -- mkdir -p /shared/scenes
#      kubectl cp level.glb kiln-files:/shared/scenes/level.glb
#   3  kubectl patch job kiln-bake --type=merge -p '{"spec":{"suspend":false}}'
#      kubectl wait --for=condition=complete job/kiln-bake --timeout=24h
#   4  kubectl patch job kiln-merge --type=merge -p '{"spec":{"suspend":false}}'
#      kubectl wait --for=condition=complete job/kiln-merge --timeout=1h
#   5  kubectl cp kiln-files:/shared/baked/level baked/level
#      kubectl delete -f tools/batch/kiln-bake-job.yaml    (the volume too: copy out first)
# kubectl logs job/kiln-merge, or kubectl logs kiln-bake-<I>-<suffix> for shard I, shows
# kiln's output; kubectl describe job kiln-bake shows failed indexes.
#
# To change N, the number of shards, change it in three places that must agree: the bake
# Job's completions (and parallelism, at most N: how many shards bake at once), its SHARDS,
# and the merge's list of shard folders, one per index 0 to N-1.
#
# The bake's flags (--quality production here) go in the bake Job's args; the merge needs
# none (they are in each shard's shard.json). --threads follows the container's CPU limit.
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: kiln-shared
spec:
  accessModes: [ReadWriteMany]
  # storageClassName: nfs-client    # a class of the cluster that offers ReadWriteMany
  resources:
    requests:
      storage: 20Gi
---
apiVersion: v1
kind: Pod
metadata:
  name: kiln-files
  labels:
    app.kubernetes.io/name: kiln
spec:
  containers:
    - name: files
      image: busybox:1.36           # tar and sleep, for kubectl cp
      command: [sleep, infinity]
      volumeMounts:
        - name: shared
          mountPath: /shared
  volumes:
    - name: shared
      persistentVolumeClaim:
        claimName: kiln-shared
---
apiVersion: batch/v1
kind: Job
metadata:
  name: kiln-bake
  labels:
    app.kubernetes.io/name: kiln
spec:
  suspend: true                     # step 3 starts it
  completionMode: Indexed           # each pod gets JOB_COMPLETION_INDEX, 0 to completions-1
  completions: 4                    # N, the number of shards (= SHARDS below)
  parallelism: 4                    # shards baked at once
  backoffLimit: 8                   # failed runs allowed, all indexes together
  template:
    metadata:
      labels:
        app.kubernetes.io/name: kiln
    spec:
      restartPolicy: OnFailure      # a failed container restarts in its pod, and resumes
      terminationGracePeriodSeconds: 60
      containers:
        - name: kiln
          image: registry.example.com/kiln:latest
          env:
            - name: SHARDS            # N again: the share is JOB_COMPLETION_INDEX of SHARDS
              value: "4"
            - name: THREADS           # the CPU limit, rounded up: kiln's worker threads
              valueFrom:
                resourceFieldRef:
                  resource: limits.cpu
                  divisor: "1"
          # JOB_COMPLETION_INDEX is set by the Job controller; $(VAR) is expanded by the
          # kubelet, so the image needs no shell.
          command: [kiln]
          args:
            - bake
            - /shared/scenes/level.glb
            - --quality
            - production
            - --threads
            - $(THREADS)
            - --shard
            - $(JOB_COMPLETION_INDEX)/$(SHARDS)
            - --resume
            - --out
            - /shared/shards/$(JOB_COMPLETION_INDEX)
          # Size memory to the scene: kiln prints each stage's peak, and report.json has it.
          resources:
            requests:
              cpu: "4"
              memory: 4Gi
            limits:
              cpu: "4"
              memory: 4Gi
          volumeMounts:
            - name: shared
              mountPath: /shared
      volumes:
        - name: shared
          persistentVolumeClaim:
            claimName: kiln-shared
---
apiVersion: batch/v1
kind: Job
metadata:
  name: kiln-merge
  labels:
    app.kubernetes.io/name: kiln
spec:
  suspend: true                     # step 4 starts it, once kiln-bake is complete
  completions: 1
  backoffLimit: 2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: kiln
    spec:
      restartPolicy: OnFailure
      containers:
        - name: kiln
          image: registry.example.com/kiln:latest
          env:
            - name: THREADS
              valueFrom:
                resourceFieldRef:
                  resource: limits.cpu
                  divisor: "1"
          command: [kiln]
          args:
            - merge
            - /shared/shards/0          # one folder per index, 0 to N-1
            - /shared/shards/1
            - /shared/shards/2
            - /shared/shards/3
            - --threads
            - $(THREADS)
            - --out
            - /shared/baked/level
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
            limits:
              cpu: "2"
              memory: 4Gi
          volumeMounts:
            - name: shared
              mountPath: /shared
      volumes:
        - name: shared
          persistentVolumeClaim:
            claimName: kiln-shared
