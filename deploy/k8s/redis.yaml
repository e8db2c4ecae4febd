# A single Redis for the Coax replicas. For production use a managed Redis or an
# operator with replication; this one keeps its append-only file on a volume and
# asks for the password in the Secret `coax-redis` (key `password`), which
# deploy/README.md says how to make; no password is kept in this repository.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: coax-redis-data
  labels: {app.kubernetes.io/name: coax-redis}
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: coax-redis
  labels: {app.kubernetes.io/name: coax-redis}
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels: {app.kubernetes.io/name: coax-redis}
  template:
    metadata:
      labels: {app.kubernetes.io/name: coax-redis}
    spec:
      containers:
        - name: redis
          image: redis:7-bookworm
          env:
            - name: REDIS_PASSWORD
              valueFrom:
                secretKeyRef: {name: coax-redis, key: password}
            # redis-cli (the readiness probe) authenticates with this variable.
            - name: REDISCLI_AUTH
              valueFrom:
                secretKeyRef: {name: coax-redis, key: password}
          args: ["--requirepass", "$(REDIS_PASSWORD)", "--appendonly", "yes", "--appendfsync", "everysec", "--save", "", "--maxmemory-policy", "noeviction"]
          ports:
            - {name: redis, containerPort: 6379}
          readinessProbe:
            exec: {command: ["redis-cli", "ping"]}
            periodSeconds: 5
          livenessProbe:
            tcpSocket: {port: redis}
            periodSeconds: 10
          resources:
            requests: {cpu: 250m, memory: 256Mi}
            limits: {cpu: "1", memory: 1Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: coax-redis-data}
---
apiVersion: v1
kind: Service
metadata:
  name: coax-redis
  labels: {app.kubernetes.io/name: coax-redis}
spec:
  selector: {app.kubernetes.io/name: coax-redis}
  ports:
    - {name: redis, port: 6379, targetPort: redis}
