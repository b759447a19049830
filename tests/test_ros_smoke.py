"""Smoke test: the pip-installed ROS 2 runtime (rclpy + Fast DDS + std_msgs) works in this venv."""

import rclpy
from std_msgs.msg import Float64


def test_rclpy_node_and_publisher_lifecycle():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        assert ctx.ok()
        node = rclpy.create_node('aeroharvest_smoke', context=ctx)
        try:
            assert node.get_name() == 'aeroharvest_smoke'
            pub = node.create_publisher(Float64, 'aeroharvest_smoke/value', 10)
            assert pub.topic_name == '/aeroharvest_smoke/value'
            pub.publish(Float64(data=1.5))
            assert node.destroy_publisher(pub)
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    assert not ctx.ok()
