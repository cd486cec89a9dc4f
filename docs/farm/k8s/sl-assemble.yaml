# Assembles a frame's tiles into frame.exr, frame.png and frame.json, the
# tiles' reports merged (run.sh, after every tile completed).
apiVersion: batch/v1
kind: Job
metadata:
  generateName: sl-assemble-
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: assemble
          image: registry.example/secondlight:0.1
          env:
            - { name: RUN, value: /data/runs/frame-0001 }
            - { name: TILES, value: "8" } # = sl-tiles.yaml's completions
          command: ["sh", "-c"]
          args:
            - >-
              i=0; set --;
              while [ "$i" -lt "$TILES" ]; do set -- "$@" "$RUN/frame.tile-$i-of-$TILES.exr"; i=$((i + 1)); done;
              exec secondlight assemble "$@"
              --out "$RUN/frame.exr" --png "$RUN/frame.png" --report "$RUN/frame.json"
          resources: { requests: { cpu: "1", memory: 2Gi }, limits: { cpu: "1", memory: 2Gi } }
          volumeMounts: [{ name: data, mountPath: /data }]
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: secondlight-data }
