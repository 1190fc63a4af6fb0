# A Kubernetes Indexed Job rendering one hmdsim dataset in 32 shards (docs/dataset.md, "On a
# cluster"). Each pod renders shard $JOB_COMPLETION_INDEX of 32 into the shared volume; a pod that is
# restarted resumes its shard (--resume). Build the image from this repository (any image with the
# hmdsim binary and the scenes; the SPEC's "headset" is relative to the SPEC file, so in a ConfigMap
# give it as an absolute path inside the image, e.g. "/opt/hmdsim/scenes/stengel2015.json"), put the
# SPEC in the ConfigMap, then:
#   kubectl create configmap hmdsim-spec --from-file=spec.json=train.json
#   kubectl apply -f docs/cluster/dataset-job.yaml
# When the Job completes, join the shard manifests (one more pod, or any machine with the volume):
#   hmdsim dataset merge /data/train -o /data/train
apiVersion: batch/v1
kind: Job
metadata:
  name: hmdsim-dataset
spec:
  completionMode: Indexed
  completions: 32
  parallelism: 32
  backoffLimit: 96  # retries over all pods; each retry resumes its shard
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: render
          image: registry.example.com/hmdsim:latest
          command: ["sh", "-c"]
          args:
            - exec hmdsim dataset /spec/spec.json -o /data/train --shard "$JOB_COMPLETION_INDEX/32" --resume --quiet
          resources:
            requests: {cpu: "8", memory: 4Gi}
            limits: {memory: 4Gi}
          volumeMounts:
            - {name: spec, mountPath: /spec, readOnly: true}
            - {name: data, mountPath: /data}
      volumes:
        - name: spec
          configMap: {name: hmdsim-spec}
        - name: data
          persistentVolumeClaim: {claimName: hmdsim-datasets}  # ReadWriteMany, shared by every pod
