"""Settings: environment parsing, the thread share, and docs that list every setting."""

from model.compute import DCOG_THREADS
from service.harness import REPO
from service.settings import Settings


def test_environment_and_thread_share(monkeypatch):
    monkeypatch.setenv("GRAINGRASP_API_KEYS", " k1, k2 ,,")
    monkeypatch.setenv("GRAINGRASP_WORKERS", "3")
    monkeypatch.setenv("GRAINGRASP_QUEUE_DEPTH", "5")
    s = Settings()
    assert s.api_keys == ["k1", "k2"] and s.workers == 3 and s.queue_depth == 5
    monkeypatch.setattr("os.cpu_count", lambda: 8)
    # A DCoG job gains nothing from a second thread: spare cores are left to other work.
    assert Settings(workers=3).torch_threads == 1 == DCOG_THREADS and Settings(workers=16).torch_threads == 1
    assert Settings(workers=3, threads_per_worker=4).torch_threads == 4
    # Flags (init arguments) win over the environment.
    assert Settings(queue_depth=7).queue_depth == 7


def test_docs_list_every_setting():
    doc = (REPO / "docs" / "service.md").read_text()
    missing = [name for name in Settings.model_fields if f"| `{name}` |" not in doc]
    assert not missing, f"docs/service.md lacks settings {missing}"
