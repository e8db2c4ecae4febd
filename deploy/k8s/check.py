#!/usr/bin/env python3
"""What deploy/k8s must keep true beyond each object's schema (which
kubernetes-validate checks): the planner's threads follow the CPU limit, a
disruption budget and a scrape configuration cover the pods, Redis asks for the
password Coax sends, and every name one object uses for another exists.

Usage: check.py DIR   (exit 1, naming each problem, when one is found)
"""

import re
import sys
from pathlib import Path

import yaml


def load(directory):
    objects = []
    for path in sorted(Path(directory).glob("*.yaml")):
        for doc in yaml.safe_load_all(path.read_text()):
            if doc is None:
                continue
            for field in ("apiVersion", "kind", "metadata"):
                if field not in doc:
                    raise SystemExit(f"{path.name}: an object without {field}")
            objects.append((path.name, doc))
    return objects


def find(objects, kind, name):
    for _, doc in objects:
        if doc["kind"] == kind and doc["metadata"]["name"] == name:
            return doc
    return None


def env_of(container):
    return {e["name"]: e for e in container.get("env", [])}


def cores(quantity):
    """A CPU quantity ("2", "1500m", 2) in cores."""
    text = str(quantity)
    return int(text[:-1]) / 1000 if text.endswith("m") else float(text)


def check(objects):
    problems = []

    def need(condition, message):
        if not condition:
            problems.append(message)

    coax = find(objects, "Deployment", "coax")
    redis = find(objects, "Deployment", "coax-redis")
    if coax is None or redis is None:
        return ["the Deployments coax and coax-redis must both exist"]

    # Selectors select the pods they were written for.
    for _, doc in objects:
        if doc["kind"] == "Deployment":
            labels = doc["spec"]["template"]["metadata"]["labels"]
            selector = doc["spec"]["selector"]["matchLabels"]
            need(selector.items() <= labels.items(),
                 f"Deployment {doc['metadata']['name']}: selector {selector} misses its pods")

    pod = coax["spec"]["template"]
    labels = pod["metadata"]["labels"]
    (container,) = [c for c in pod["spec"]["containers"] if c["name"] == "coax"]
    env = env_of(container)
    ports = {p["name"]: p["containerPort"] for p in container.get("ports", [])}

    # The planner's threads: from the CPU limit, in whole cores.
    limit = container.get("resources", {}).get("limits", {}).get("cpu")
    need(limit is not None, "coax: no CPU limit")
    threads = env.get("COAX_PLANNER_THREADS", {})
    ref = threads.get("valueFrom", {}).get("resourceFieldRef", {})
    need(ref.get("resource") == "limits.cpu" and str(ref.get("divisor")) == "1"
         and ref.get("containerName") == "coax",
         "coax: COAX_PLANNER_THREADS must come from the container's limits.cpu, divisor 1")
    if limit is not None:
        need(cores(limit) >= 1 and cores(limit).is_integer(),
             f"coax: the CPU limit {limit} is not a whole number of cores (the threads round up)")
        requests = container["resources"].get("requests", {}).get("cpu")
        need(requests is not None and cores(requests) <= cores(limit),
             "coax: the CPU request must be set and at most the limit")

    # A disruption budget over the same pods, that lets a drain proceed.
    budgets = [d for _, d in objects if d["kind"] == "PodDisruptionBudget"
               and d["spec"]["selector"]["matchLabels"].items() <= labels.items()]
    need(len(budgets) == 1, "coax: exactly one PodDisruptionBudget must cover the pods")
    hpa = find(objects, "HorizontalPodAutoscaler", "coax")
    replicas = hpa["spec"]["minReplicas"] if hpa else coax["spec"]["replicas"]
    for budget in budgets:
        spec = budget["spec"]
        if "minAvailable" in spec:
            need(int(spec["minAvailable"]) < replicas, "coax: minAvailable blocks every drain")
        else:
            need(int(spec.get("maxUnavailable", 0)) >= 1, "coax: maxUnavailable must be ≥ 1")

    # Scraping: annotations at the metrics port, and a ServiceMonitor at a named
    # port of a Service that selects the pods.
    notes = pod["metadata"].get("annotations", {})
    need(notes.get("prometheus.io/scrape") == "true", "coax: no prometheus.io/scrape annotation")
    need(notes.get("prometheus.io/path") == "/metrics", "coax: prometheus.io/path is not /metrics")
    need(notes.get("prometheus.io/port") == str(ports.get("http")),
         "coax: prometheus.io/port is not the http port")
    service = find(objects, "Service", "coax")
    need(service is not None and service["spec"]["selector"].items() <= labels.items(),
         "Service coax must select the coax pods")
    monitor = find(objects, "ServiceMonitor", "coax")
    need(monitor is not None, "no ServiceMonitor coax")
    if monitor and service:
        need(monitor["spec"]["selector"]["matchLabels"].items()
             <= service["metadata"]["labels"].items(),
             "ServiceMonitor coax does not select the Service coax")
        names = {p["name"] for p in service["spec"]["ports"]}
        for endpoint in monitor["spec"]["endpoints"]:
            need(endpoint["port"] in names, f"ServiceMonitor: no Service port {endpoint['port']}")
            need(endpoint.get("path") == "/metrics", "ServiceMonitor: path is not /metrics")

    # Redis asks for the password of the Secret, and Coax sends the same one.
    (server,) = redis["spec"]["template"]["spec"]["containers"]
    redis_env = env_of(server)
    args = server.get("args", [])
    need("--requirepass" in args, "coax-redis: no --requirepass")
    if "--requirepass" in args:
        value = args[args.index("--requirepass") + 1]
        var = re.fullmatch(r"\$\((\w+)\)", value)
        need(var is not None, "coax-redis: the password must come from a variable, not the manifest")
        if var:
            secret = redis_env.get(var.group(1), {}).get("valueFrom", {}).get("secretKeyRef")
            need(secret is not None, f"coax-redis: {var.group(1)} is not from a Secret")
            store = env.get("COAX_STORE", {}).get("value", "")
            used = re.fullmatch(r"redis://:\$\((\w+)\)@([\w-]+):(\d+)/\d+", store)
            need(used is not None, f"coax: COAX_STORE {store!r} sends no password variable")
            if used and secret:
                names = list(env)
                need(names.index(used.group(1)) < names.index("COAX_STORE"),
                     "coax: the password variable must come before COAX_STORE to be expanded")
                theirs = env.get(used.group(1), {}).get("valueFrom", {}).get("secretKeyRef")
                need(theirs == secret, "coax sends another Secret than Redis asks for")
                redis_service = find(objects, "Service", used.group(2))
                need(redis_service is not None
                     and any(p["port"] == int(used.group(3)) for p in redis_service["spec"]["ports"]),
                     f"no Service {used.group(2)} with port {used.group(3)}")
    need(redis_env.get("REDISCLI_AUTH", {}).get("valueFrom", {}).get("secretKeyRef") is not None,
         "coax-redis: the readiness probe's redis-cli needs REDISCLI_AUTH")
    need("noeviction" in args, "coax-redis: maxmemory-policy must be noeviction")
    return problems


def main():
    directory = sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parent
    objects = load(directory)
    problems = check(objects)
    for p in problems:
        print(f"deploy/k8s: {p}", file=sys.stderr)
    if problems:
        return 1
    print(f"deploy/k8s: {len(objects)} objects, 0 problems")
    return 0


if __name__ == "__main__":
    sys.exit(main())
