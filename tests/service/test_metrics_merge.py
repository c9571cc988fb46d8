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
