"""Test subscriber for the ros2cli tests (plain rclpy, independent of iajr_ros2cli).

  listener.py TOPIC TYPE [--count K] [--qos reliable|best_effort] [--transient-local]

Prints 'READY' once subscribed, then one JSON line per message: every field in .msg order,
nested messages as objects, arrays as lists, floats with repr precision.
"""

import argparse
import array
import json
import sys

import numpy
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy


def import_type(name):
    pkg, _, cls = name.split('/')
    module = __import__(f'{pkg}.msg', fromlist=[cls])
    return getattr(module, cls)


def plain(value):
    if hasattr(value, 'get_fields_and_field_types'):
        return {k: plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        return [plain(v) for v in value]
    if isinstance(value, numpy.generic):
        return value.item()
    if isinstance(value, bytes):
        return list(value)
    return value


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('topic')
    parser.add_argument('type')
    parser.add_argument('--count', type=int, default=0)
    parser.add_argument('--qos', default='reliable')
    parser.add_argument('--transient-local', action='store_true')
    args = parser.parse_args()

    rclpy.init()
    node = rclpy.create_node('listener')
    qos = QoSProfile(depth=10)
    if args.qos == 'best_effort':
        qos.reliability = QoSReliabilityPolicy.BEST_EFFORT
    if args.transient_local:
        qos.durability = QoSDurabilityPolicy.TRANSIENT_LOCAL
    received = 0

    def callback(msg):
        nonlocal received
        received += 1
        print(json.dumps(plain(msg)), flush=True)
        if args.count and received >= args.count:
            raise SystemExit(0)

    node.create_subscription(import_type(args.type), args.topic, callback, qos)
    print('READY', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
