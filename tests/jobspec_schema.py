#!/usr/bin/env python3
"""Validates job specs against the JobSpec schema of openapi.json (JSON Schema 2020-12, the dialect
of OpenAPI 3.1) with python3-jsonschema, for tests/test_openapi_schema.cpp.

usage: jobspec_schema.py OPENAPI.json CASES.json RESULTS.json
CASES.json is an array of documents; RESULTS.json gets one {"valid": bool, "error": str} per case.
It also writes, as its last element, {"descriptions": [...]}: every description in the schema.
"""
import json
import sys

import jsonschema


def descriptions(node, out):
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "description" and isinstance(value, str):
                out.append(value)
            descriptions(value, out)
    elif isinstance(node, list):
        for value in node:
            descriptions(value, out)


def main():
    openapi_path, cases_path, results_path = sys.argv[1:4]
    with open(openapi_path, encoding="utf-8") as f:
        document = json.load(f)
    with open(cases_path, encoding="utf-8") as f:
        cases = json.load(f)
    # The schema with the document's components beside it, so its "#/components/..." refs resolve.
    schema = {"$ref": "#/components/schemas/JobSpec", "components": document["components"]}
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    results = []
    for case in cases:
        error = jsonschema.exceptions.best_match(validator.iter_errors(case))
        results.append({"valid": error is None,
                        "error": "" if error is None else
                        "/" + "/".join(str(p) for p in error.absolute_path) + ": " + error.message})
    texts = []
    descriptions(document["components"]["schemas"], texts)
    results.append({"descriptions": texts})
    with open(results_path, "w", encoding="utf-8") as f:
        json.dump(results, f)


if __name__ == "__main__":
    main()
