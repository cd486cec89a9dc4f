# Pass 1 of a frame, once: the photon file every tile reads (run.sh).
apiVersion: batch/v1
kind: Job
metadata:
  generateName: sl-photons-
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: photons
          image: registry.example/secondlight:0.1
          env:
            - { name: CONFIG, value: /data/configs/spotlight-room.toml }
            - { name: RUN, value: /data/runs/frame-0001 }
            - { name: THREADS, value: "4" } # = the cpu limit
          command: ["sh", "-c"]
          args:
            - >-
              mkdir -p "$RUN" &&
              exec secondlight photons "$CONFIG" --out "$RUN/pass1.slp" --set threads="$THREADS"
          resources: { requests: { cpu: "4", memory: 8Gi }, limits: { cpu: "4", memory: 8Gi } }
          volumeMounts: [{ name: data, mountPath: /data }]
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: secondlight-data }
