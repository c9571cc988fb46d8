"""``serve --ray`` losing a whole node: a two-node cluster (ray.cluster_utils.Cluster, a head of
1 CPU holding the router and one render replica, a node of 1 CPU holding the other), the node
removed under a steady load (test_ray_serve.through_a_loss).  Each request gets its image (the
router sends what the lost replica held to the head's) or a JSON 503, never a 500 or a hang;
the head's replica serves on."""

from __future__ import annotations

import time

import httpx
import pytest

from .test_ray_serve import check_a_loss, free_port, in_flight_scene, through_a_loss

pytestmark = [pytest.mark.ray, pytest.mark.service, pytest.mark.slow]
ROUTER = "wgpu_shade_router"  # the head's custom resource: the router stays there


def _nodes_of(ray_state, deployment: str) -> list[str]:
    actors = ray_state.list_actors(filters=[("state", "=", "ALIVE")], limit=1000)
    return [a.node_id for a in actors if a.class_name == f"ServeReplica:wgpu-shade:{deployment}"]


def test_a_lost_node_costs_its_requests_a_retry():
    import ray
    from ray import serve
    from ray.cluster_utils import Cluster
    from ray.util import state as ray_state

    from wgpu_shade.service.config import ServiceConfig
    from wgpu_shade.service.ray_serve import _start_hub, application

    cluster = Cluster(initialize_head=True,
                      head_node_args={"num_cpus": 1, "resources": {ROUTER: 1}})
    node = cluster.add_node(num_cpus=1)
    ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False)
    port = free_port()
    try:
        hub = _start_hub(ray)  # (kept: the driver owns it)
        ray.get(hub.merged.remote())
        serve.start(proxy_location="HeadOnly", http_options={"host": "127.0.0.1", "port": port})
        app = application(ServiceConfig(max_pixels=256 * 256, queue_size=8), 2, None,
                          router_resource=ROUTER)
        serve.run(app, name="wgpu-shade", route_prefix="/", blocking=False)
        url = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 240
        while len(_nodes_of(ray_state, "render")) < 2 or httpx.get(
                url + "/readyz", timeout=30).status_code != 200:
            assert time.monotonic() < deadline, "the deployment did not come up"
            time.sleep(1)
        head = ray.get_runtime_context().get_node_id()
        assert _nodes_of(ray_state, "router") == [head]
        assert sorted(_nodes_of(ray_state, "render")) == sorted([head, node.node_id])
        replies = through_a_loss(url, in_flight_scene(128), lambda: cluster.remove_node(node))
    finally:
        serve.shutdown()
        ray.shutdown()
        cluster.shutdown()
    check_a_loss(replies)
