"""A TCP proxy on 127.0.0.1 that can turn into a blackhole: ``mute()`` stops forwarding in both directions while
every socket stays open, as a PLC (or a switch) that stops answering without closing the connection does.

    with Blackhole(server_port) as hole:      # clients connect to hole.port
        ...
        hole.mute()
"""
from __future__ import annotations

import selectors
import socket
import threading
import time


class Blackhole:
    def __init__(self, target_port: int, target_host: str = "127.0.0.1") -> None:
        self._target = (target_host, target_port)
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.bind(("127.0.0.1", 0))
        self._listener.listen(8)
        self._listener.setblocking(False)
        self.port = self._listener.getsockname()[1]
        self._sel = selectors.DefaultSelector()
        self._sel.register(self._listener, selectors.EVENT_READ, None)
        self._peers: dict[socket.socket, socket.socket] = {}
        self._muted = threading.Event()
        self._stop = threading.Event()
        self.muted_at: float | None = None            # time.perf_counter() of mute()
        self._thread = threading.Thread(target=self._run, name="blackhole", daemon=True)

    def __enter__(self) -> "Blackhole":
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def mute(self) -> None:
        self.muted_at = time.perf_counter()
        self._muted.set()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for s in list(self._peers) + [self._listener]:
            try:
                s.close()
            except OSError:
                pass
        self._sel.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            for key, _ in self._sel.select(timeout=0.02):
                sock = key.fileobj
                if sock is self._listener:
                    self._accept()
                    continue
                try:
                    data = sock.recv(65536)
                except OSError:
                    data = b""
                if not data:
                    self._drop(sock)
                elif not self._muted.is_set():
                    try:
                        self._peers[sock].sendall(data)
                    except (OSError, KeyError):
                        self._drop(sock)
                # muted: read and discard; nothing goes through, nothing is closed

    def _accept(self) -> None:
        try:
            client, _ = self._listener.accept()
        except OSError:
            return
        upstream = socket.create_connection(self._target, timeout=2.0)
        for s in (client, upstream):
            s.setblocking(True)
            s.settimeout(None)
            self._sel.register(s, selectors.EVENT_READ, None)
        self._peers[client], self._peers[upstream] = upstream, client

    def _drop(self, sock: socket.socket) -> None:
        other = self._peers.pop(sock, None)
        for s in (sock, other):
            if s is None:
                continue
            self._peers.pop(s, None)
            try:
                self._sel.unregister(s)
            except (KeyError, ValueError):
                pass
            s.close()
