# The tiles of a frame as an Indexed Job: pod I renders tile I of TILES
# (run.sh). TILES must equal completions. A tile whose EXR exists is done,
# so running the frame again renders only the tiles that failed.
apiVersion: batch/v1
kind: Job
metadata:
  generateName: sl-tiles-
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: tile
          image: registry.example/secondlight:0.1
          env:
            - { name: CONFIG, value: /data/configs/spotlight-room.toml }
            - { name: RUN, value: /data/runs/frame-0001 }
            - { name: TILES, value: "8" } # = completions
            - { name: THREADS, value: "4" } # = the cpu limit
          command: ["sh", "-c"]
          args:
            - >-
              test -f "$RUN/frame.tile-$JOB_COMPLETION_INDEX-of-$TILES.exr" ||
              exec secondlight render "$CONFIG"
              --tile "$JOB_COMPLETION_INDEX/$TILES"
              --set photons.load="$RUN/pass1.slp"
              --set threads="$THREADS"
              --set output.exr="$RUN/frame.exr"
              --set output.report="$RUN/frame.json"
          resources: { requests: { cpu: "4", memory: 8Gi }, limits: { cpu: "4", memory: 8Gi } }
          volumeMounts: [{ name: data, mountPath: /data }]
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: secondlight-data }
