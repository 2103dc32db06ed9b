"""A deadline on every unary gRPC call to the NI gRPC Device Server.

nidaqmx's gRPC interpreter calls the server without a deadline, so a server that stops
answering (frozen, suspended, its host gone) blocks the caller forever: a DAQmx read
timeout is the server's to enforce, and a frozen server enforces nothing. With this
interceptor every call without its own timeout gets one, and a call that runs past it
fails with DEADLINE_EXCEEDED, which errors.py turns into a DeviceTimeoutError naming
the operation. Streaming calls (event subscriptions) are left alone: they are meant to
stay open.
"""

from __future__ import annotations

import collections

import grpc


class _CallDetails(
    collections.namedtuple(
        "_CallDetails",
        ("method", "timeout", "metadata", "credentials", "wait_for_ready", "compression"),
    ),
    grpc.ClientCallDetails,
):
    pass


class DefaultDeadline(grpc.UnaryUnaryClientInterceptor):
    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s

    def intercept_unary_unary(self, continuation, client_call_details, request):
        if client_call_details.timeout is None:
            client_call_details = _CallDetails(
                client_call_details.method,
                self.timeout_s,
                client_call_details.metadata,
                client_call_details.credentials,
                getattr(client_call_details, "wait_for_ready", None),
                getattr(client_call_details, "compression", None),
            )
        return continuation(client_call_details, request)


def with_default_deadline(channel: grpc.Channel, timeout_s: float) -> grpc.Channel:
    return grpc.intercept_channel(channel, DefaultDeadline(timeout_s))
