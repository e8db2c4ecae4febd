# The Coax replicas: every one serves every session (they share Redis), so the
# Service balances freely and the HorizontalPodAutoscaler may add or remove pods.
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
            - {name: COAX_STORE, value: "redis://coax-redis:6379/0"}
            - {name: COAX_LOG_FORMAT, value: json}
            - {name: COAX_MAX_SESSIONS, value: "100000"}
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
            requests: {cpu: 500m, memory: 128Mi}
            limits: {memory: 512Mi}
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
