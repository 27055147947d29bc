"""The README walk-through with a client generated from the committed OpenAPI document
(issue 23 item 2): openapi-python-client's package for `openapi/openapi.json`, used as a design
tool would use it. Every response must parse into its generated type without loss: the parsed
object's `to_dict()` equals the JSON the service sent, so a field the document does not
describe, or describes with the wrong type, fails here.

Run by .ci/client: python walkthrough.py BASE_URL DATA_DIR (the generated package `aerorom_client`
on PYTHONPATH).
"""

import io
import json
import re
import sys
import time
import zipfile
from pathlib import Path

from aerorom_client import AuthenticatedClient
from aerorom_client.api.datasets import (
    create_dataset,
    delete_dataset,
    get_dataset,
    get_dataset_data,
    list_datasets,
)
from aerorom_client.api.jobs import (
    create_job,
    get_job,
    get_job_result,
    get_job_result_plot,
    list_jobs,
)
from aerorom_client.api.models import (
    delete_model,
    evaluate_model,
    get_model,
    get_model_plot,
    get_state_space,
    get_state_space_mat,
    get_state_space_npz,
    list_models,
)
from aerorom_client.api.service import healthz, readyz
from aerorom_client.models import (
    DatasetPage,
    DatasetSummary,
    DiscretizeJobRequest,
    EvaluateRequest,
    EvaluateResponse,
    FlutterCases,
    FlutterModelJobRequest,
    FlutterPlotKind,
    Health,
    Job,
    JobPage,
    ModelPage,
    ModelSummary,
    ParametricDataset,
    PlotKind,
    Problem,
    RealizeJobRequest,
    ReduceJobRequest,
    ResponseDataset,
    StateSpace,
)
from aerorom_client.types import File

CHECKED = []


def lossless(response, expected_type, status):
    """The parsed body is of the generated type and says what the JSON said, every field."""
    assert response.status_code == status, (response.status_code, response.content[:400])
    parsed = response.parsed
    assert isinstance(parsed, expected_type), (type(parsed), response.content[:400])
    sent = normal(json.loads(response.content))
    again = normal(parsed.to_dict())
    assert again == sent, f"{expected_type.__name__} lost or changed fields:\n{diff(sent, again)}"
    CHECKED.append(expected_type.__name__)
    return parsed


TIMESTAMP = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|\+00:00)$")


def normal(value):
    """Timestamps as instants: the generated type is a datetime, written back as +00:00."""
    if isinstance(value, dict):
        return {k: normal(v) for k, v in value.items()}
    if isinstance(value, list):
        return [normal(v) for v in value]
    if isinstance(value, str) and TIMESTAMP.match(value):
        return value.replace("+00:00", "Z")
    return value


def diff(sent, again, path=""):
    if isinstance(sent, dict) and isinstance(again, dict):
        lines = []
        for key in sorted(set(sent) | set(again)):
            if key not in again:
                lines.append(f"{path}.{key}: dropped")
            elif key not in sent:
                lines.append(f"{path}.{key}: added {again[key]!r}")
            else:
                lines.extend(diff(sent[key], again[key], f"{path}.{key}"))
        return "\n".join(lines) if not path else lines
    if sent != again:
        return [f"{path}: {sent!r} became {again!r}"]
    return []


def wait(client, job_id, timeout=600):
    started = time.time()
    while True:
        job = lossless(get_job.sync_detailed(job_id, client=client), Job, 200)
        if job.status.value in ("succeeded", "failed", "cancelled"):
            assert job.status.value == "succeeded", job.to_dict()
            return job
        assert time.time() - started < timeout, f"job {job_id} still {job.status.value}"
        time.sleep(0.2)


def file_of(response, content_type):
    assert response.status_code == 200, (response.status_code, response.content[:200])
    assert response.headers["content-type"].startswith(content_type), response.headers
    assert isinstance(response.parsed, File), type(response.parsed)
    return response.parsed.payload.read()


def main(base_url, data_dir):
    data = Path(data_dir)
    # the open mode: the bearer scheme is optional and a token is ignored
    client = AuthenticatedClient(base_url=base_url, token="open-mode", raise_on_unexpected_status=True)

    lossless(healthz.sync_detailed(client=client), Health, 200)
    lossless(readyz.sync_detailed(client=client), Health, 200)

    # dataset → realize → state space → evaluate
    body = json.loads((data / "random40.json").read_text())
    summary = lossless(
        create_dataset.sync_detailed(client=client, body=ResponseDataset.from_dict(body)),
        DatasetSummary,
        201,
    )
    lossless(get_dataset.sync_detailed(summary.id, client=client), DatasetSummary, 200)
    stored = lossless(get_dataset_data.sync_detailed(summary.id, client=client), ResponseDataset, 200)
    assert stored.to_dict()["samples"] == body["samples"]
    request = RealizeJobRequest.from_dict(
        {"kind": "realize", "dataset_id": summary.id, "options": {"tolerance": 1e-8}}
    )
    job = lossless(create_job.sync_detailed(client=client, body=request), Job, 202)
    job = wait(client, job.id)
    model_id = job.model_id
    lossless(get_model.sync_detailed(model_id, client=client), ModelSummary, 200)
    ss = lossless(get_state_space.sync_detailed(model_id, client=client), StateSpace, 200)
    order = len(ss.a)
    evaluate = EvaluateRequest.from_dict({"frequencies": [0.5, 1.0, 2.0], "frequency_unit": "hz"})
    lossless(
        evaluate_model.sync_detailed(model_id, client=client, body=evaluate),
        EvaluateResponse,
        200,
    )
    # the options' own types: an integer order and "auto" (once typed `object`)
    for order_option in (8, "auto"):
        RealizeJobRequest.from_dict(
            {"kind": "realize", "dataset_id": summary.id, "options": {"order": order_option}}
        )

    # files: MATLAB, NumPy, SVG
    mat = file_of(get_state_space_mat.sync_detailed(model_id, client=client), "application/x-matlab-data")
    assert mat[:6] == b"MATLAB", mat[:40]
    npz = file_of(get_state_space_npz.sync_detailed(model_id, client=client), "application/octet-stream")
    assert "A.npy" in zipfile.ZipFile(io.BytesIO(npz)).namelist()
    svg = file_of(get_model_plot.sync_detailed(model_id, PlotKind.BODE, client=client), "image/svg+xml")
    assert b"<svg" in svg[:400], svg[:200]

    # reduce → discretize
    reduce = ReduceJobRequest.from_dict(
        {"kind": "reduce", "model_id": model_id, "options": {"order": 10}}
    )
    job = wait(client, lossless(create_job.sync_detailed(client=client, body=reduce), Job, 202).id)
    reduced_id = job.model_id
    reduced = lossless(get_state_space.sync_detailed(reduced_id, client=client), StateSpace, 200)
    assert len(reduced.a) == 10 < order, (len(reduced.a), order)
    # an exact hold of a model with a polynomial part (the reduction keeps D1, D2) is refused
    # when posted, naming the model; the Loewner-driven method reads only the response
    exact = DiscretizeJobRequest.from_dict(
        {"kind": "discretize", "model_id": reduced_id, "options": {"sampling_time": 0.01, "method": "tustin"}}
    )
    problem = lossless(create_job.sync_detailed(client=client, body=exact), Problem, 422)
    assert [e.field for e in problem.errors] == ["model_id"], problem.to_dict()
    # (order: Algorithm 1 as written, the Loewner step of order 10; the default `states` fit is
    # the slow path of issue 24)
    discretize = DiscretizeJobRequest.from_dict(
        {"kind": "discretize", "model_id": reduced_id, "options": {"sampling_time": 0.01, "order": 10}}
    )
    job = wait(client, lossless(create_job.sync_detailed(client=client, body=discretize), Job, 202).id)
    discrete = lossless(get_state_space.sync_detailed(job.model_id, client=client), StateSpace, 200)
    assert discrete.time.value == "discrete", discrete.to_dict()

    # paging to the end, one item a page
    for listing, page_type in (
        (list_models, ModelPage),
        (list_jobs, JobPage),
        (list_datasets, DatasetPage),
    ):
        seen, cursor = [], None
        while True:
            kwargs = {"limit": 1} if cursor is None else {"limit": 1, "cursor": cursor}
            page = lossless(listing.sync_detailed(client=client, **kwargs), page_type, 200)
            seen.extend(item.id for item in page.items)
            cursor = page.next_cursor
            if not cursor:
                break
        assert len(seen) == len(set(seen)) and seen, seen

    # a bad dataset: the problem document names the field
    bad = dict(body, frequencies=list(reversed(body["frequencies"])))
    problem = lossless(
        create_dataset.sync_detailed(client=client, body=ResponseDataset.from_dict(bad)), Problem, 422
    )
    assert any(e.field.startswith("frequencies") for e in problem.errors), problem.to_dict()

    # the parametric path at Mach 0.52; its data read back as the parametric variant
    body = json.loads((data / "possio_train.json").read_text())
    summary = lossless(
        create_dataset.sync_detailed(client=client, body=ParametricDataset.from_dict(body)),
        DatasetSummary,
        201,
    )
    stored = lossless(get_dataset_data.sync_detailed(summary.id, client=client), ParametricDataset, 200)
    assert stored.parameter.value == "mach" and len(stored.samples) == len(body["samples"])
    assert [s.mach for s in stored.samples] == [s["mach"] for s in body["samples"]]
    request = RealizeJobRequest.from_dict(
        {
            "kind": "realize",
            "dataset_id": summary.id,
            "options": {"parametric": {"method": "global_basis"}, "tolerance": 1e-6},
        }
    )
    job = wait(client, lossless(create_job.sync_detailed(client=client, body=request), Job, 202).id)
    at = lossless(
        get_state_space.sync_detailed(job.model_id, client=client, mach=0.52), StateSpace, 200
    )
    assert at.mach == 0.52, at.to_dict()

    # flutter of paper 000's flap section with that model (the README's structure): the result
    # document and its V-g plot; two Mach numbers make the listed form
    structure = {
        "mass": [[1, 0.2, 0.002], [0.2, 0.5, 0.0216], [0.002, 0.0216, 0.02]],
        "stiffness": [[3684.49, 0, 0], [0, 5000, 0], [0, 0, 162]],
        "output_scale": [-1, 2, 2],
    }
    flutter = FlutterModelJobRequest.from_dict(
        {
            "kind": "flutter",
            "model_id": job.model_id,
            "options": {
                "structure": structure,
                "reference_length": 0.5,
                "density": 0.21136,
                "velocities": {"from": 30.0, "to": 120.0, "count": 19},
                "mach": [0.15, 0.52],
            },
        }
    )
    done = wait(client, lossless(create_job.sync_detailed(client=client, body=flutter), Job, 202).id)
    assert done.model_id is None and done.result_url == f"/v1/jobs/{done.id}/result", done.to_dict()
    result = lossless(get_job_result.sync_detailed(done.id, client=client), FlutterCases, 200)
    assert len(result.cases) == 2 and result.cases[1].mach == 0.52, result.to_dict()
    assert any(c.kind.value == "flutter" for c in result.cases[0].crossings), result.to_dict()
    svg = file_of(
        get_job_result_plot.sync_detailed(done.id, FlutterPlotKind.V_G, client=client, mach=0.52),
        "image/svg+xml",
    )
    assert b"<svg" in svg[:400], svg[:200]

    # delete: models first (a dataset with running jobs is kept), then the datasets
    for page in list_models.sync(client=client).items:
        r = delete_model.sync_detailed(page.id, client=client)
        assert r.status_code == 204, (r.status_code, r.content)
    for page in list_datasets.sync(client=client).items:
        r = delete_dataset.sync_detailed(page.id, client=client)
        assert r.status_code == 204, (r.status_code, r.content)
    assert list_models.sync(client=client).items == []
    print(f"generated client: {len(CHECKED)} responses parsed without loss ({len(set(CHECKED))} types)")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
