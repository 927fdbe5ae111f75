"""The vocabulary both job backends share: states, stored errors, the progress rule, retry-after."""

import json

from model.errors import InputError
from service.jobs.base import (
    STATES,
    TERMINAL,
    JobState,
    cancelled_error,
    error_body,
    retry_after_s,
    timeout_error,
    view_progress,
    worker_lost_error,
)


def test_states_are_the_strings_the_store_and_api_carry():
    assert STATES == ("queued", "running", "succeeded", "failed", "cancelled")
    assert set(TERMINAL) == {"succeeded", "failed", "cancelled"} and JobState.RUNNING not in TERMINAL
    assert json.dumps({JobState.QUEUED: JobState.FAILED}) == '{"queued": "failed"}'
    assert JobState("cancelled") is JobState.CANCELLED


def test_stored_errors_name_type_detail_and_field():
    assert error_body(InputError("n_samples must be in 1..8, got 9", "n_samples")) == {
        "type": "InputError",
        "detail": "n_samples must be in 1..8, got 9",
        "field": "n_samples",
    }
    assert error_body(ZeroDivisionError("division by zero")) == {
        "type": "InternalError",
        "detail": "ZeroDivisionError: division by zero",
        "field": None,
    }
    assert timeout_error(90.0)["detail"] == "the job ran longer than the limit of 90 s"
    assert cancelled_error("cancelled while queued") == {
        "type": "Cancelled",
        "detail": "cancelled while queued",
        "field": None,
    }
    assert worker_lost_error("its worker died")["type"] == "WorkerLost"


def test_progress_rule_of_a_view():
    assert view_progress("succeeded", None, 600) == (600, 600)
    assert view_progress("succeeded", 120, 600) == (600, 600)  # done is all of it, whatever was reported
    assert view_progress("running", 120, 600) == (120, 600)
    assert view_progress("running", None, 600) is None  # started, nothing reported yet
    assert view_progress("queued", 120, 600) is None and view_progress("failed", 300, 600) is None


def test_retry_after_shares_the_jobs_ahead_among_workers_within_an_hour():
    assert retry_after_s(10.0, 3, 2) == 15
    assert retry_after_s(10.0, 0, 2) == 5  # at least the next job
    assert retry_after_s(0.01, 1, 8) == 1 and retry_after_s(1e6, 5, 1) == 3600
    assert retry_after_s(10.0, 1, 0) == 10  # no worker alive counts as one
