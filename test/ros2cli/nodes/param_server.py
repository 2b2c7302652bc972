"""Test node with parameters and services for the ros2cli tests (plain rclpy, independent of
iajr_ros2cli and of the iajr nodes).

  param_server.py [--ros-args -r __node:=NAME -r __ns:=/NS]      (default name: cli_param_node)

Parameters (one of every type):
  flag True, count 7, gain 2.5, label 'idle', blob [0x01, 0xff] (byte array),
  flags [True, False], counts [1, 2, 3], gains [0.5, 1.5], labels ['a', 'b'],
  nested.inner.value 1.25, dyn (declared with dynamic typing and no value: NOT_SET),
  ro 1.0 (read-only).
The on-set-parameters callback refuses ``gain`` outside [0, 10] with the reason
REASON.format(value) and ``label`` values that are empty with 'label must not be empty'.

Services (each call prints 'CALL <service> <time.monotonic()>'):
  ~/enable           std_srvs/srv/SetBool         -> success=data, message='enabled: <data>'
  ~/set_camera_info  sensor_msgs/srv/SetCameraInfo -> success=True,
                     status_message='<width>x<height> <frame_id> d=<list(d)> k=<list(k)>'
  ~/_hidden_reset    std_srvs/srv/Empty            (hidden: a token starts with '_')

Prints 'READY' once everything exists.
"""

import sys
import time

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.executors import ExternalShutdownException
from sensor_msgs.srv import SetCameraInfo
from std_srvs.srv import Empty, SetBool

GAIN_LIMITS = (0.0, 10.0)
REASON = 'gain = {!r} is outside [0.0, 10.0]'


def main():
    rclpy.init(args=sys.argv)
    node = rclpy.create_node('cli_param_node')
    node.declare_parameter('flag', True)
    node.declare_parameter('count', 7)
    node.declare_parameter('gain', 2.5)
    node.declare_parameter('label', 'idle')
    node.declare_parameter('blob', [b'\x01', b'\xff'])
    node.declare_parameter('flags', [True, False])
    node.declare_parameter('counts', [1, 2, 3])
    node.declare_parameter('gains', [0.5, 1.5])
    node.declare_parameter('labels', ['a', 'b'])
    node.declare_parameter('nested.inner.value', 1.25)
    node.declare_parameter('dyn', None, ParameterDescriptor(dynamic_typing=True))
    node.declare_parameter('ro', 1.0, ParameterDescriptor(read_only=True))

    def on_set(params):
        for p in params:
            if p.name == 'gain' and not GAIN_LIMITS[0] <= p.value <= GAIN_LIMITS[1]:
                return SetParametersResult(successful=False, reason=REASON.format(p.value))
            if p.name == 'label' and p.value == '':
                return SetParametersResult(successful=False, reason='label must not be empty')
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)

    def log_call(name):
        print(f'CALL {name} {time.monotonic():.6f}', flush=True)

    def enable(request, response):
        log_call('enable')
        response.success = request.data
        response.message = f'enabled: {request.data}'
        return response

    def set_camera_info(request, response):
        log_call('set_camera_info')
        ci = request.camera_info
        response.success = True
        response.status_message = (f'{ci.width}x{ci.height} {ci.header.frame_id} '
                                   f'd={list(ci.d)} k={[float(v) for v in ci.k]}')
        return response

    def reset(request, response):
        log_call('_hidden_reset')
        return response

    services = [node.create_service(SetBool, '~/enable', enable),
                node.create_service(SetCameraInfo, '~/set_camera_info', set_camera_info),
                node.create_service(Empty, '~/_hidden_reset', reset)]
    print('READY', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        del services
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
