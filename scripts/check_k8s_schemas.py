#!/usr/bin/python3
"""Validates the rendered Kubernetes manifests against the API schemas.

Checks every object of the rendered overlay (deploy/k8s/overlays/production
through `kubectl kustomize`, or a rendered file given as argument) against
the schema of its apiVersion/kind, as the API server would with strict field
validation: types, enums, required fields, patterns and bounds, and unknown
fields (they are errors here, as with `kubectl apply --validate=strict`).
Not checked: CEL rules (x-kubernetes-validations), formats, admission.

The schemas are not in this repository: you supply a directory of them
(--schemas DIR or FLOC_K8S_SCHEMAS), taken from the releases you deploy:
  - CRD YAML files (spec.versions[].schema.openAPIV3Schema), e.g. Envoy
    Gateway's gateway.envoyproxy.io_backendtrafficpolicies.yaml and the
    Gateway API's standard-channel gateway.networking.k8s.io_*.yaml;
  - Kubernetes OpenAPI v3 JSON documents (components.schemas with
    x-kubernetes-group-version-kind), e.g. api__v1_openapi.json and
    apis__apps__v1_openapi.json from kubernetes' api/openapi-spec/v3.

Prints "validated" or "no schema" per object; exit 1 on any violation,
77 (skipped) when the schema directory is absent or holds no schema.
Needs python3-yaml and python3-jsonschema (Debian packages).
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys

import yaml

ROOT = pathlib.Path(__file__).resolve().parent.parent
COMBINATORS = ("allOf", "anyOf", "oneOf", "not")


def kubernetes_to_jsonschema(node, strict=True):
    """Returns a JSON Schema copy of an OpenAPI v3 / CRD schema node.

    x-kubernetes-* keywords stay as annotations, except: int-or-string
    accepts integers and strings; preserve-unknown-fields keeps unknown
    fields; `nullable` admits null. Elsewhere an object with `properties`
    and no `additionalProperties` rejects unknown fields (strict), except
    inside allOf/anyOf/oneOf/not, which only restate fields of the parent.
    """
    if isinstance(node, list):
        return [kubernetes_to_jsonschema(n, strict) for n in node]
    if not isinstance(node, dict):
        return node
    out = {}
    for key, value in node.items():
        if key in ("properties", "patternProperties", "$defs", "schemas"):
            out[key] = {k: kubernetes_to_jsonschema(v, True) for k, v in value.items()}
        elif key in COMBINATORS:
            out[key] = kubernetes_to_jsonschema(value, False)
        elif key in ("description", "example", "default", "enum", "required"):
            out[key] = value  # data, not schemas
        else:
            out[key] = kubernetes_to_jsonschema(value, True)
    if node.get("x-kubernetes-int-or-string"):
        out.pop("type", None)
        out.setdefault("anyOf", [{"type": "integer"}, {"type": "string"}])
    if node.get("nullable") and "type" in out:
        out["type"] = [out["type"], "null"]
    if (strict and "properties" in node and "additionalProperties" not in node
            and not node.get("x-kubernetes-preserve-unknown-fields")):
        out["additionalProperties"] = False
    return out


def load_schemas(directory):
    """Maps (group, version, kind) to (schema, source file, served)."""
    schemas = {}
    for path in sorted(directory.rglob("*")):
        if path.suffix == ".json":
            docs = [json.loads(path.read_text())]
        elif path.suffix in (".yaml", ".yml"):
            docs = list(yaml.safe_load_all(path.read_text()))
        else:
            continue
        for doc in docs:
            if not isinstance(doc, dict):
                continue
            if doc.get("kind") == "CustomResourceDefinition":
                spec = doc["spec"]
                for v in spec["versions"]:
                    schema = v.get("schema", {}).get("openAPIV3Schema")
                    if schema:
                        key = (spec["group"], v["name"], spec["names"]["kind"])
                        schemas[key] = (kubernetes_to_jsonschema(schema), path.name,
                                        v.get("served", True))
            elif "schemas" in doc.get("components", {}):
                components = kubernetes_to_jsonschema(doc["components"])
                for name, schema in doc["components"]["schemas"].items():
                    for gvk in schema.get("x-kubernetes-group-version-kind", []):
                        key = (gvk["group"], gvk["version"], gvk["kind"])
                        root = {"$ref": "#/components/schemas/" + name,
                                "components": components}
                        schemas[key] = (root, path.name, True)
    return schemas


def render():
    return subprocess.run(
        [os.environ.get("KUBECTL", "kubectl"), "kustomize",
         str(ROOT / "deploy/k8s/overlays/production")],
        check=True, capture_output=True, text=True).stdout


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("manifest", nargs="?",
                        help="rendered manifest file ('-' for stdin); "
                             "default: kubectl kustomize of the production overlay")
    parser.add_argument("--schemas", default=os.environ.get("FLOC_K8S_SCHEMAS"),
                        help="directory of CRD YAML / OpenAPI v3 JSON files "
                             "(default: $FLOC_K8S_SCHEMAS)")
    args = parser.parse_args()

    directory = pathlib.Path(args.schemas) if args.schemas else None
    if directory is None or not directory.is_dir():
        print(f"check_k8s_schemas: no schema directory ({args.schemas or 'unset'}); skipped")
        return 77
    try:
        import jsonschema
    except ImportError:
        print("check_k8s_schemas: python3-jsonschema not installed; skipped")
        return 77
    schemas = load_schemas(directory)
    if not schemas:
        print(f"check_k8s_schemas: no CRD or OpenAPI schema in {directory}; skipped")
        return 77

    if args.manifest == "-":
        text = sys.stdin.read()
    elif args.manifest:
        text = pathlib.Path(args.manifest).read_text()
    else:
        text = render()
    objects = [d for d in yaml.safe_load_all(text) if d]

    failures = 0
    for obj in objects:
        group, _, version = obj.get("apiVersion", "").rpartition("/")
        kind = obj.get("kind", "")
        name = f"{kind}/{obj.get('metadata', {}).get('name', '?')} ({obj.get('apiVersion')})"
        if (group, version, kind) not in schemas:
            print(f"  no schema  {name}")
            continue
        schema, source, served = schemas[(group, version, kind)]
        validator = jsonschema.Draft202012Validator(schema)
        errors = sorted(validator.iter_errors(obj), key=lambda e: list(e.absolute_path))
        if not served:
            errors.insert(0, f"version {version} is not served by {source}")
        if not errors:
            print(f"  validated  {name} against {source}")
            continue
        failures += 1
        print(f"  INVALID    {name} against {source}:")
        for e in errors:
            if isinstance(e, str):
                print(f"      {e}")
            else:
                path = ".".join(str(p) for p in e.absolute_path) or "(object)"
                print(f"      {path}: {e.message[:300]}")
    print(f"check_k8s_schemas: {len(objects)} objects, {failures} invalid, "
          f"schemas from {directory}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
