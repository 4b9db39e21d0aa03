"""What tests/test_serve.py drives ``hyperseed-nb serve`` with: the server as a subprocess,
one GET, the listening sockets, a prefix-stripping reverse proxy and wslink's hello."""

from __future__ import annotations

import asyncio
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import aiohttp
from aiohttp import web

ROOT = Path(__file__).resolve().parents[1]
URL = re.compile(r"hyperseed-nb serve: (http://\S+)")


class Server:
    """``hyperseed-nb serve ARGS`` in a subprocess, up once it printed its URL."""

    def __init__(self, *args: str, timeout: float = 300.0) -> None:
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hyperseed_nb.cli", "serve", *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT,
        )  # fmt: skip
        self.out: list[str] = []
        deadline = time.time() + timeout
        while time.time() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.out.append(line)
            m = URL.search(line)
            if m:
                self.url = m.group(1)
                self.base, self.token = self.url.split("?token=")
                self.port = int(re.search(r":(\d+)/", self.url).group(1))
                return
        self.proc.kill()
        raise RuntimeError(f"serve did not start: {''.join(self.out)}{self.proc.stderr.read()}")

    def interrupt(self, timeout: float = 60.0) -> tuple[int, str, str]:
        """Ctrl-C: the exit status, and the rest of stdout and stderr."""
        self.proc.send_signal(signal.SIGINT)
        out, err = self.proc.communicate(timeout=timeout)
        return self.proc.returncode, "".join(self.out) + out, err

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


def get(url: str, cookies: dict | None = None, redirects: bool = False):
    """(status, body, response headers, cookies set) of one GET."""

    async def go():
        jar = aiohttp.CookieJar(unsafe=True)  # (unsafe: cookies of an IP address host)
        async with aiohttp.ClientSession(cookie_jar=jar, cookies=cookies) as s:
            async with s.get(url, allow_redirects=redirects) as r:
                body = await r.text(errors="replace")
                got = {c.key: c.value for c in jar}
                return r.status, body, r.headers, got

    return asyncio.run(go())


def listening(port: int) -> list[str]:
    """The local addresses of the sockets listening on ``port`` (Linux /proc/net/tcp*)."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for row in Path(table).read_text().splitlines()[1:]:
            local, state = row.split()[1], row.split()[3]
            addr, p = local.split(":")
            if int(p, 16) == port and state == "0A":  # (0A: LISTEN)
                if len(addr) == 8:
                    found.append(socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
                else:
                    found.append(addr)
    return found


class StrippingProxy:
    """A reverse proxy (aiohttp, in a thread) that forwards ``PREFIX<rest>`` to
    ``http://127.0.0.1:PORT/<rest>``, the prefix taken off, websockets included: what
    JupyterHub's jupyter-server-proxy does for ``/user/NAME/proxy/PORT/``."""

    HOP = {"host", "connection", "upgrade", "content-length", "transfer-encoding",
           "content-encoding", "keep-alive", "sec-websocket-key", "sec-websocket-version",
           "sec-websocket-extensions"}  # fmt: skip

    def __init__(self, port: int, prefix: str) -> None:
        self.target, self.prefix = f"127.0.0.1:{port}", prefix
        self.loop = asyncio.new_event_loop()
        ready = threading.Event()
        threading.Thread(target=self._run, args=(ready,), daemon=True).start()
        ready.wait(10)
        self.url = f"http://127.0.0.1:{self.port}{prefix}"

    def _run(self, ready: threading.Event) -> None:
        asyncio.set_event_loop(self.loop)
        app = web.Application()
        app.router.add_route("*", "/{tail:.*}", self._handle)
        self.runner = web.AppRunner(app)
        self.loop.run_until_complete(self.runner.setup())
        site = web.TCPSite(self.runner, "127.0.0.1", 0)
        self.loop.run_until_complete(site.start())
        self.port = site._server.sockets[0].getsockname()[1]
        ready.set()
        self.loop.run_forever()

    async def _handle(self, request: web.Request) -> web.StreamResponse:
        if not request.path_qs.startswith(self.prefix):
            return web.Response(status=404, text="not under the proxy's prefix")
        rest = request.path_qs[len(self.prefix) :]
        headers = {k: v for k, v in request.headers.items() if k.lower() not in self.HOP}
        async with aiohttp.ClientSession(auto_decompress=True) as session:
            if request.headers.get("upgrade", "").lower() == "websocket":
                url = f"ws://{self.target}/{rest}"
                async with session.ws_connect(url, headers=headers, max_msg_size=0) as up:
                    down = web.WebSocketResponse(max_msg_size=0)
                    await down.prepare(request)
                    await asyncio.gather(self._pump(up, down), self._pump(down, up))
                    return down
            url = f"http://{self.target}/{rest}"
            async with session.request(request.method, url, headers=headers,
                                       data=await request.read(),
                                       allow_redirects=False) as r:  # fmt: skip
                body = await r.read()
                out = web.Response(status=r.status, body=body)
                for k, v in r.headers.items():
                    if k.lower() not in self.HOP:
                        out.headers.add(k, v)
                return out

    @staticmethod
    async def _pump(src, dst) -> None:
        async for msg in src:
            if msg.type == aiohttp.WSMsgType.BINARY:
                await dst.send_bytes(msg.data)
            elif msg.type == aiohttp.WSMsgType.TEXT:
                await dst.send_str(msg.data)
            else:
                break
        await dst.close()

    def close(self) -> None:
        asyncio.run_coroutine_threadsafe(self.runner.cleanup(), self.loop).result(10)
        self.loop.call_soon_threadsafe(self.loop.stop)


def hello(url: str, cookies: dict | None, secret: str) -> dict:
    """wslink's hello over the app's websocket: the reply (``result`` or ``error``), or
    ``{"refused": status}`` when the handshake is refused."""
    import msgpack
    from wslink.chunking import UnChunker, generate_chunks

    async def go():
        async with aiohttp.ClientSession(cookies=cookies) as s:
            try:
                ws = await s.ws_connect(url)
            except aiohttp.WSServerHandshakeError as e:
                return {"refused": e.status}
            hello = {"wslink": "1.0", "id": "system:c0:0", "method": "wslink.hello",
                     "args": [{"secret": secret}], "kwargs": {}}  # fmt: skip
            for chunk in generate_chunks(msgpack.packb(hello), 0):
                await ws.send_bytes(chunk)
            unchunk = UnChunker()
            async for msg in ws:
                if msg.type != aiohttp.WSMsgType.BINARY:
                    break
                reply = unchunk.process_chunk(msg.data)  # (the whole message, unpacked)
                if reply is not None:
                    if reply.get("id") == "system:c0:0":
                        await ws.close()
                        return reply
            return {"closed": True}

    return asyncio.run(asyncio.wait_for(go(), 60))
