"""The exported OpenAPI document is current, and the live API conforms to it (schemathesis).

schemathesis generates valid and invalid requests for every operation from the spec and checks each
response: no server error, a documented status code and content type, a body matching its schema, 401
for missing or wrong API keys, 405 (with Allow) for unsupported methods, 4xx for invalid data.
Not checked: that every schema-valid body is accepted: whether polygons are simple and disjoint is not
expressible in JSON Schema, so a schema-valid object may rightly be a 422.
"""

from __future__ import annotations

import httpx
import pytest
import schemathesis
from _service_server import REPO, Server, wait_for
from hypothesis import HealthCheck, given, settings
from schemathesis import GenerationMode, checks

from service.export_openapi import render

API_KEY = "schemathesis-key"


def test_exported_spec_is_up_to_date() -> None:
    current = (REPO / "openapi" / "openapi.json").read_text()
    assert current == render(), "openapi/openapi.json is stale: run `make openapi`"


def test_spec_documents_every_route() -> None:
    import json

    spec = json.loads(render())
    assert set(spec["paths"]) >= {
        "/healthz", "/readyz", "/metrics", "/v1/objects", "/v1/objects/{object_id}",
        "/v1/objects/{object_id}/maximal-cages", "/v1/objects/{object_id}/minimal-cages",
        "/v1/objects/{object_id}/queries",
    }  # fmt: skip
    query = spec["paths"]["/v1/objects/{object_id}/queries"]["post"]
    assert query["requestBody"]["content"]["application/json"]["schema"]["title"] == "QueryIn"
    assert {"401", "404", "409", "413", "422"} <= set(query["responses"])


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory):
    srv = Server(tmp_path_factory.mktemp("schemathesis"), {"CAGING_API_KEYS": API_KEY}).start()
    # /readyz is a 503 while the worker compiles the kernels (a loaded machine takes seconds): wait it out
    wait_for(lambda: httpx.get(f"{srv.url}/readyz", timeout=5).status_code == 200, 120, 0.2, "/readyz")
    yield srv
    srv.stop()


@pytest.mark.parametrize("mode", [GenerationMode.POSITIVE, GenerationMode.NEGATIVE], ids=["valid", "invalid"])
def test_api_conforms_to_its_spec(live: Server, mode: GenerationMode) -> None:
    schema = schemathesis.openapi.from_url(f"{live.url}/openapi.json")

    @given(case=schema.as_strategy(mode))
    @settings(max_examples=150, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    def check(case: schemathesis.Case) -> None:
        case.call_and_validate(
            headers={"X-API-Key": API_KEY}, timeout=30, excluded_checks=[checks.positive_data_acceptance]
        )

    check()
