"""Test publisher for the ros2cli tests (plain rclpy, independent of iajr_ros2cli).

  talker.py [--name N] --pub TOPIC TYPE [YAML [QOS]] [--pub ...] [--sub TOPIC TYPE]
            [--rate HZ] [--count K] [--ros-args ...]

Each --pub creates one publisher (QOS: reliable|best_effort, optionally +transient_local)
publishing the message built from YAML (a mapping, set recursively with setattr) at --rate.
Prints 'READY' once all publishers exist, then 'SENT <n>' after each round if --verbose.
"""

import argparse
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.utilities import remove_ros_args
import yaml


def import_type(name):
    pkg, _, cls = name.split('/')
    module = __import__(f'{pkg}.msg', fromlist=[cls])
    return getattr(module, cls)


def fill(msg, values):
    for key, value in values.items():
        current = getattr(msg, key)
        if isinstance(value, dict):
            fill(current, value)
        else:
            setattr(msg, key, value)
    return msg


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--name', default='talker')
    parser.add_argument('--pub', nargs='+', action='append', default=[],
                        metavar=('TOPIC', 'TYPE'))
    parser.add_argument('--rate', type=float, default=10.0)
    parser.add_argument('--count', type=int, default=0)
    parser.add_argument('--sub', nargs=2, action='append', default=[], metavar=('TOPIC', 'TYPE'))
    args = parser.parse_args(remove_ros_args(sys.argv)[1:])

    rclpy.init()
    node = rclpy.create_node(args.name)
    pubs = []
    for spec in args.pub:
        topic, type_name = spec[0], spec[1]
        values = yaml.safe_load(spec[2]) if len(spec) > 2 else {}
        qos_name = spec[3] if len(spec) > 3 else 'reliable'
        qos = QoSProfile(depth=10)
        qos.reliability = (QoSReliabilityPolicy.BEST_EFFORT if 'best_effort' in qos_name
                           else QoSReliabilityPolicy.RELIABLE)
        if 'transient_local' in qos_name:
            qos.durability = QoSDurabilityPolicy.TRANSIENT_LOCAL
        cls = import_type(type_name)
        pubs.append((node.create_publisher(cls, topic, qos), fill(cls(), values)))
    subs = [node.create_subscription(import_type(t), topic, lambda m: None, 10)
            for topic, t in args.sub]
    sent = 0

    def tick():
        nonlocal sent
        for pub, msg in pubs:
            pub.publish(msg)
        sent += 1
        if args.count and sent >= args.count:
            raise SystemExit(0)

    node.create_timer(1.0 / args.rate, tick)
    print('READY', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
        pass
    finally:
        del subs
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
