#!/usr/bin/env bash
# Renders the Kubernetes overlay with kubectl's built-in kustomize (offline)
# and checks the invariants sessions depend on: header hashing on
# x-floc-session, no ClientIP/SourceIP affinity and no bounded-load hashing,
# gRPC health probes, a numeric non-root user, and a pod grace period longer
# than flocd's drain. Exit 77 (skipped) when kubectl is not installed.
# Then, only when FLOC_K8S_SCHEMAS names a directory of API schemas (CRD
# YAML, Kubernetes OpenAPI v3 JSON), scripts/check_k8s_schemas.py validates
# the rendered objects against them; otherwise that step is skipped.
set -euo pipefail
schemas=${FLOC_K8S_SCHEMAS:+$(realpath -m -- "$FLOC_K8S_SCHEMAS")}
cd "$(dirname "$0")/.."
KUBECTL=${KUBECTL:-kubectl}
if ! command -v "$KUBECTL" >/dev/null; then
  echo "check_k8s: kubectl not installed; skipped"
  exit 77
fi
rendered=$(mktemp)
trap 'rm -f "$rendered"' EXIT
"$KUBECTL" kustomize deploy/k8s/overlays/production > "$rendered"
/usr/bin/python3 - "$rendered" deploy/k8s/base/flocd.textproto <<'PY'
import re, sys, yaml
docs = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
by_kind = {}
for d in docs:
    by_kind.setdefault(d["kind"], []).append(d)
errors = []
def check(ok, msg):
    if not ok:
        errors.append(msg)
text = open(sys.argv[1]).read()
check("SourceIP" not in text and "ClientIP" not in text, "no SourceIP/ClientIP affinity anywhere")
check("hashBalanceFactor" not in text and "BoundedLoad" not in text, "no bounded-load hashing")
(policy,) = by_kind["BackendTrafficPolicy"]
lb = policy["spec"]["loadBalancer"]
check(lb["type"] == "ConsistentHash", "load balancer is ConsistentHash")
headers = [h["name"] for h in lb["consistentHash"].get("headers", [])]
check(headers == ["x-floc-session"], f"hash on x-floc-session only, got {headers}")
(route,) = by_kind["GRPCRoute"]
check(policy["spec"]["targetRefs"][0]["name"] == route["metadata"]["name"], "policy targets the route")
services = {m["method"]["service"] for r in route["spec"]["rules"] for m in r["matches"]}
check({"floc.v1.Localization", "floc.v1.FloorplanAdmin"} <= services, "route carries both services")
(svc,) = by_kind["Service"]
check(svc["spec"].get("sessionAffinity", "None") == "None", "Service has no session affinity")
(dep,) = by_kind["Deployment"]
pod = dep["spec"]["template"]["spec"]
(c,) = pod["containers"]
check(isinstance(pod["securityContext"]["runAsUser"], int) and pod["securityContext"]["runAsUser"] > 0,
      "numeric non-root user")
for probe in ("readinessProbe", "livenessProbe", "startupProbe"):
    check("grpc" in c.get(probe, {}), f"{probe} uses gRPC health")
conf = open(sys.argv[2]).read()
grace = float(re.search(r"shutdown_grace_s:\s*([0-9.]+)", conf).group(1))
check(pod["terminationGracePeriodSeconds"] > grace + 1,
      f"terminationGracePeriodSeconds {pod['terminationGracePeriodSeconds']} > shutdown_grace_s {grace} + 1")
check(dep["spec"]["replicas"] >= 2, "several replicas")
config_maps = {m["name"] for m in by_kind["ConfigMap"] for m in [m["metadata"]]}
used = {v["configMap"]["name"] for v in pod["volumes"] if "configMap" in v}
check(used <= config_maps, f"config maps {used} rendered ({config_maps})")
if errors:
    print("check_k8s: FAILED:\n  " + "\n  ".join(errors))
    sys.exit(1)
print(f"check_k8s: {len(docs)} objects rendered; routing, probes and security invariants hold")
PY
if [[ -n "$schemas" && -d "$schemas" ]]; then
  rc=0
  /usr/bin/python3 scripts/check_k8s_schemas.py --schemas "$schemas" "$rendered" || rc=$?
  if [[ $rc -eq 77 ]]; then
    echo "check_k8s: schema check skipped"
  elif [[ $rc -ne 0 ]]; then
    exit 1
  fi
else
  echo "check_k8s: schema check skipped (FLOC_K8S_SCHEMAS=${schemas:-unset}: no such directory of CRD/OpenAPI schemas)"
fi
