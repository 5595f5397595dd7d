"""soft_arm_common.spin.let_out: a stopping node waits for its reliable subscribers to acknowledge
what it sent (a recorder that is not scheduled keeps it waiting, up to the bound), so that a node
that exits right after its last publish does not take those messages with it."""
import os
import signal
import subprocess
import sys
import time

LISTENER = """
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
rclpy.init()
n = rclpy.create_node('listener')
n.create_subscription(String, 'chatter', lambda m: None, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
print('up', flush=True)
rclpy.spin(n)
"""


def test_a_stopping_node_waits_for_a_stalled_subscriber_and_not_longer():
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from soft_arm_common.spin import let_out
    from std_msgs.msg import String

    listener = subprocess.Popen([sys.executable, "-c", LISTENER], stdout=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        assert listener.stdout.readline().strip() == "up"
        node = rclpy.create_node("talker", context=context)
        pub = node.create_publisher(String, "chatter", QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        end = time.monotonic() + 30.0
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.05)
        assert pub.get_subscription_count() == 1
        pub.publish(String(data="first"))
        assert let_out(node, 10.0)                 # a listener that runs acknowledges
        os.kill(listener.pid, signal.SIGSTOP)      # a recorder the machine does not schedule
        for _ in range(50):
            pub.publish(String(data="x" * 1000))
        t0 = time.monotonic()
        assert not let_out(node, 1.0)              # waited for, up to the bound, and said so
        waited = time.monotonic() - t0
        assert 0.9 <= waited < 5.0, waited
        os.kill(listener.pid, signal.SIGCONT)
        assert let_out(node, 30.0)                 # scheduled again: everything acknowledged
        node.destroy_node()
    finally:
        os.kill(listener.pid, signal.SIGCONT)
        listener.kill()
        listener.wait()
        rclpy.try_shutdown(context=context)
