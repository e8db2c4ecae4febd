# The Coax replicas: every one serves every session (they share Redis), so the
# Service balances freely and the HorizontalPodAutoscaler may add or remove pods.
# Needs the Secret `coax-redis` (key `password`, URL-safe: hex), made as
# deploy/README.md says, before `kubectl apply`.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: coax
  labels: {app.kubernetes.io/name: coax}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: coax}
  template:
    metadata:
      labels: {app.kubernetes.io/name: coax}
      # For a Prometheus that discovers pods by annotation; with the Prometheus
      # Operator, servicemonitor.yaml instead.
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
      containers:
        - name: coax
          image: coax:latest
          imagePullPolicy: IfNotPresent
          env:
            - {name: COAX_BIND, value: "0.0.0.0:8080"}
            - name: REDIS_PASSWORD
              valueFrom:
                secretKeyRef: {name: coax-redis, key: password}
            # $(REDIS_PASSWORD) is expanded by Kubernetes from the variable above.
            - {name: COAX_STORE, value: "redis://:$(REDIS_PASSWORD)@coax-redis:6379/0"}
            - {name: COAX_LOG_FORMAT, value: json}
            - {name: COAX_MAX_SESSIONS, value: "100000"}
            # The planner's threads = the CPU limit in whole cores, rounded up
            # (divisor 1); without it the pool takes one thread per core of the
            # node. Keep the limit a whole number of cores (deploy/README.md).
            - name: COAX_PLANNER_THREADS
              valueFrom:
                resourceFieldRef: {containerName: coax, resource: limits.cpu, divisor: "1"}
          ports:
            - {name: http, containerPort: 8080}
          # Ready only while Redis answers: a pod that cannot reach it gets no traffic.
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          # Alive as long as the process answers, whatever Redis does: restarting
          # pods does not bring Redis back.
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            initialDelaySeconds: 5
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          resources:
            requests: {cpu: "1", memory: 128Mi}
            limits: {cpu: "2", memory: 512Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
      # SIGTERM starts a graceful shutdown that finishes the requests in flight.
      terminationGracePeriodSeconds: 40
---
apiVersion: v1
kind: Service
metadata:
  name: coax
  labels: {app.kubernetes.io/name: coax}
spec:
  selector: {app.kubernetes.io/name: coax}
  ports:
    - {name: http, port: 80, targetPort: http}
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: coax
  labels: {app.kubernetes.io/name: coax}
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: coax
  minReplicas: 3
  maxReplicas: 12
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
---
# A node drain or cluster upgrade evicts at most one replica at a time; the others
# serve every session meanwhile.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: coax
  labels: {app.kubernetes.io/name: coax}
spec:
  maxUnavailable: 1
  selector:
    matchLabels: {app.kubernetes.io/name: coax}
