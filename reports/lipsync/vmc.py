"""VMC protocol output of live lip-sync: per frame, one OSC bundle of blendshape messages over UDP
(``/VMC/Ext/Blend/Val`` name weight, per ARKit blendshape, then ``/VMC/Ext/Blend/Apply``), as VTuber
applications (VSeeFace, VNyan, Warudo, ...) read them for "perfect sync" ARKit models."""

from __future__ import annotations

import socket
import struct

from common.errors import VsynthError


def _osc_string(s: str) -> bytes:
    b = s.encode("utf-8") + b"\0"
    return b + b"\0" * (-len(b) % 4)


def osc_message(address: str, *args) -> bytes:
    """An OSC 1.0 message with string and float32 arguments."""
    tags = "," + "".join("s" if isinstance(a, str) else "f" for a in args)
    body = b"".join(_osc_string(a) if isinstance(a, str) else struct.pack(">f", float(a)) for a in args)
    return _osc_string(address) + _osc_string(tags) + body


def osc_bundle(messages) -> bytes:
    """An OSC bundle (time tag 1: immediately) of messages."""
    return _osc_string("#bundle") + struct.pack(">Q", 1) + b"".join(struct.pack(">i", len(m)) + m for m in messages)


class VMCSender:
    """Per frame, one OSC bundle of VMC blendshape messages to ``host:port`` over UDP (see the module
    docstring); nobody listening is not an error (UDP)."""

    def __init__(self, host: str, port: int):
        try:
            self.address = (socket.gethostbyname(host), int(port))
        except (OSError, ValueError) as exc:
            raise VsynthError(f"--vmc {host}:{port}: not an address to send to ({exc})") from None
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sent = 0

    def send(self, frame: dict):
        msgs = [osc_message("/VMC/Ext/Blend/Val", name, w) for name, w in frame["weights"].items()]
        msgs.append(osc_message("/VMC/Ext/Blend/Apply"))
        try:
            self._sock.sendto(osc_bundle(msgs), self.address)
            self.sent += 1
        except OSError:                    # e.g. no route for a moment: the frame is lost, the stream goes on
            pass

    def close(self):
        self._sock.close()
