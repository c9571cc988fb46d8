"""Ray Serve's /metrics adds every replica's registry up (service.metrics.merge_exposition, held
by the hub actor of service/ray_serve.py): counters and histograms summed over every replica,
gauges over the live ones (device_ready the least), the result valid Prometheus text."""

from __future__ import annotations

from prometheus_client.parser import text_string_to_metric_families

from wgpu_shade.service.metrics import Metrics, merge_exposition


def _values(text: bytes) -> dict[str, float]:
    out = {}
    for fam in text_string_to_metric_families(text.decode()):
        for s in fam.samples:
            labels = ",".join(f"{k}={v}" for k, v in sorted(s.labels.items()))
            out[f"{s.name}{{{labels}}}" if labels else s.name] = s.value
    return out


def test_counters_histograms_and_gauges_add_up_as_documented():
    a, b, gone = Metrics(), Metrics(), Metrics()
    for m, n in ((a, 2), (b, 1), (gone, 4)):
        for _ in range(n):
            m.rendered(0.1, 0.05)
    a.failed("overloaded")
    a.set_queue_depth(2), b.set_queue_depth(1), gone.set_queue_depth(7)
    a.set_device_ready(True), b.set_device_ready(False), gone.set_device_ready(True)
    v = _values(merge_exposition([(a.own_text(), True), (b.own_text(), True),
                                  (gone.own_text(), False)]))
    assert v["wgpu_shade_renders_total"] == 7  # what the gone replica counted stays counted
    assert v["wgpu_shade_failures_total{kind=overloaded}"] == 1
    assert v["wgpu_shade_request_seconds_count"] == 7
    assert v["wgpu_shade_request_seconds_bucket{le=0.1}"] == 7
    assert v["wgpu_shade_queue_depth"] == 3  # the live replicas' only
    assert v["wgpu_shade_device_ready"] == 0  # the least of the live ones
    one = _values(merge_exposition([(a.own_text(), True)]))
    assert one == _values(a.own_text())  # one replica: its own numbers, unchanged


def test_the_hub_holds_live_replicas_and_one_retired_sum():
    """Replicas come and go (each restart a new actor id): the hub keeps the last registry of
    those heard from within RETIRE_S and folds the others' counters into one retired sum, so
    what it holds stays bounded in bytes while the totals keep counting every render."""
    from wgpu_shade.service.ray_serve import RETIRE_S, MetricsHub

    now = [0.0]
    hub = MetricsHub(clock=lambda: now[0])
    held = []
    for k in range(40):  # 40 replicas in turn, two alive at a time, 3 renders each
        m = Metrics()
        for _ in range(3):
            m.rendered(0.1, 0.05)
        m.set_queue_depth(1)
        hub.push(f"replica-{k}", m.own_text())
        held.append(hub.nbytes)
        now[0] += RETIRE_S / 1.5
    v = _values(hub.merged())
    assert v["wgpu_shade_renders_total"] == 120  # the retired ones' renders stay counted
    assert v["wgpu_shade_request_seconds_count"] == 120
    assert v["wgpu_shade_replicas{state=retired}"] == 39  # all but the last
    assert "wgpu_shade_queue_depth" not in v  # nobody pushed within LIVE_S of now
    one = len(m.own_text())
    assert max(held) <= 4 * one, (max(held), one)  # two snapshots and the sum, not 40
    with __import__("pytest").raises(ValueError, match="MAX_SNAPSHOT_BYTES"):
        hub.push("huge", b"#" * (1 << 20))


def test_a_merged_text_merges_again_as_itself():
    """The hub folds merged texts into merged texts: each counter's TYPE line names its
    sample (``..._total``), so a merge of a merge is the plain sum, with no sample twice."""
    m = Metrics()
    m.rendered(0.1, 0.05)
    m.failed("overloaded")
    once = merge_exposition([(m.own_text(), False)])
    twice = merge_exposition([(once, False), (m.own_text(), False)])
    assert "# TYPE wgpu_shade_renders_total counter" in once.decode()
    lines = [ln for ln in twice.decode().splitlines() if not ln.startswith("#")]
    assert len(lines) == len({ln.rsplit(" ", 1)[0] for ln in lines}), "a sample twice"
    assert _values(twice)["wgpu_shade_renders_total"] == 2
    assert _values(twice)["wgpu_shade_failures_total{kind=overloaded}"] == 2
