# For the Prometheus Operator (its CRDs must be installed): scrape every Coax pod
# behind the Service. A Prometheus that discovers pods by annotation needs only
# coax.yaml's `prometheus.io/*` annotations instead. With `--metrics-key` set, add
# `authorization: {credentials: {name: …, key: …}}` to the endpoint.
apiVersion: monitoring.coreos.com/v1
kind: ServiceMonitor
metadata:
  name: coax
  labels: {app.kubernetes.io/name: coax}
spec:
  selector:
    matchLabels: {app.kubernetes.io/name: coax}
  endpoints:
    - port: http
      path: /metrics
      interval: 15s
