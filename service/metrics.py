"""Prometheus metrics of one service process (its own registry, so apps in one process don't clash).

Workers report through the job backend over their pipes, so no multiprocess mode is needed.
"""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest

LATENCY_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300, 600)


class ServiceMetrics:
    def __init__(self):
        self.registry = r = CollectorRegistry()
        self.requests = Counter("graingrasp_http_requests", "HTTP requests", ["route", "method", "status"], registry=r)
        self.latency = Histogram(
            "graingrasp_http_request_duration_seconds",
            "HTTP request latency",
            ["route", "method"],
            buckets=LATENCY_BUCKETS,
            registry=r,
        )
        self.grpc_requests = Counter("graingrasp_grpc_requests", "gRPC calls", ["method", "code"], registry=r)
        self.queue_depth = Gauge("graingrasp_queue_depth", "jobs waiting for a worker", registry=r)
        self.jobs_running = Gauge("graingrasp_jobs_running", "jobs on a worker", registry=r)
        self.jobs_by_state = Gauge("graingrasp_jobs", "jobs in the store by state", ["state"], registry=r)
        self.jobs_finished = Counter(
            "graingrasp_jobs_finished", "jobs that ended, by final state", ["state"], registry=r
        )
        self.job_seconds = Histogram(
            "graingrasp_job_duration_seconds", "time on a worker of succeeded jobs", buckets=LATENCY_BUCKETS, registry=r
        )
        self.rejected = Counter("graingrasp_jobs_rejected_queue_full", "submissions refused with 429", registry=r)
        self.worker_restarts = Gauge("graingrasp_worker_restarts", "worker processes replaced since start", registry=r)
        self.workers_alive = Gauge("graingrasp_workers_alive", "worker processes with models loaded", registry=r)

    def job_finished(self, state: str, seconds: float | None) -> None:
        self.jobs_finished.labels(state).inc()
        if state == "succeeded" and seconds is not None:
            self.job_seconds.observe(seconds)

    def render(self, stats) -> bytes:
        """The exposition text, with the gauges set from the backend's ``BackendStats`` now."""
        self.queue_depth.set(stats.queue_depth)
        self.jobs_running.set(stats.running)
        for state, n in stats.jobs.items():
            self.jobs_by_state.labels(state).set(n)
        self.worker_restarts.set(stats.worker_restarts)
        self.workers_alive.set(stats.workers_alive)
        return generate_latest(self.registry)
