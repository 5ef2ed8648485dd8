"""Parameter service calls as ``ros2 param set/get/describe`` make them, from a test's own node."""

from __future__ import annotations

from typing import Any


class ParameterServices:
    """SetParameters / GetParameters / DescribeParameters on other nodes, spun on ``executor``."""

    def __init__(self, node: Any, executor: Any) -> None:
        self.node, self.executor = node, executor

    def call(self, service: str, srv_type: type, request: Any) -> Any:
        client = self.node.create_client(srv_type, service)
        try:
            assert client.wait_for_service(timeout_sec=20.0), f"no service {service}"
            future = client.call_async(request)
            self.executor.spin_until_future_complete(future, timeout_sec=20.0)
            assert future.done(), f"{service}: no answer"
            return future.result()
        finally:
            self.node.destroy_client(client)

    def set(self, node: str, name: str, value: Any) -> Any:
        """The SetParametersResult of one change (a list value is sent as a string array)."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        param = Parameter(name, Parameter.Type.STRING_ARRAY, value) if isinstance(value, list) \
            else Parameter(name, value=value)
        request = SetParameters.Request(parameters=[param.to_parameter_msg()])
        return self.call(f"{node}/set_parameters", SetParameters, request).results[0]

    def get(self, node: str, name: str) -> Any:
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        values = self.call(f"{node}/get_parameters", GetParameters, GetParameters.Request(names=[name])).values
        return parameter_value_to_python(values[0])

    def describe(self, node: str, names: list[str]) -> Any:
        from rcl_interfaces.srv import DescribeParameters

        return self.call(f"{node}/describe_parameters", DescribeParameters,
                         DescribeParameters.Request(names=names)).descriptors
