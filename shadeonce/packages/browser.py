"""Headless Chromium with WebGPU and WebGL2 on SwiftShader, driven from Python with the stdlib.

A page is served from loopback by a small HTTP server (folders mounted by URL prefix, web/'s
node_modules among them); Chromium opens it, and the page POSTs one JSON document to /result
when it is done (or /error with what went wrong). Nothing else talks to the browser, so no
DevTools client is needed: the page reads its own pixels back (drawImage + getImageData) and
sends them. The flags that give WebGPU and WebGL2 without a GPU are in docs/browser.md.

A browser that cannot start, a page that never answers and a page that reports an error are all
a `BrowserError`; callers (the tests) let it fail, never skip.
"""
from __future__ import annotations

import http.server
import json
import mimetypes
import os
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path
from typing import Mapping

ROOT = Path(__file__).resolve().parent.parent.parent
WEB = ROOT / "web"
NODE_MODULES = WEB / "node_modules"

# --headless: Chromium 112+'s new headless mode (the default since 132), which has WebGPU;
# --enable-unsafe-webgpu: WebGPU on Linux, where Chromium ships it behind this flag;
# --enable-features=Vulkan --use-vulkan=swiftshader: Dawn on SwiftShader's CPU Vulkan;
# --use-angle=swiftshader --enable-unsafe-swiftshader: WebGL2 through ANGLE on SwiftShader
# (Chromium refuses the software fallback without the second flag); --no-sandbox: we run as root
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--enable-unsafe-webgpu", "--enable-features=Vulkan",
                  "--use-vulkan=swiftshader", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--no-first-run", "--no-default-browser-check", "--disable-extensions", "--mute-audio",
                  "--disable-background-networking", "--disable-component-update")
TIMEOUT = 120.0  # seconds for one page, start-up included


class BrowserError(RuntimeError):
    """Chromium did not start, the page did not answer in time, or it reported an error."""


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    raise BrowserError("no chromium on PATH; scripts/setup.sh installs Debian's chromium (run it as root)")


def _server(mounts: Mapping[str, Path], answer: dict, done: threading.Event) -> http.server.ThreadingHTTPServer:
    prefixes = sorted(mounts, key=len, reverse=True)

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            path = self.path.split("?", 1)[0]
            for prefix in prefixes:
                if path.startswith(prefix):
                    folder = Path(mounts[prefix]).resolve()
                    file = (folder / path[len(prefix):].lstrip("/")).resolve()
                    if file.is_file() and folder in file.parents:
                        body = file.read_bytes()
                        kind = "text/javascript" if file.suffix in (".js", ".mjs") else \
                            mimetypes.guess_type(file.name)[0] or "application/octet-stream"
                        self.send_response(200)
                        self.send_header("Content-Type", kind)
                        self.send_header("Content-Length", str(len(body)))
                        self.send_header("Cache-Control", "no-store")
                        self.end_headers()
                        self.wfile.write(body)
                        return
            self.send_error(404)

        def do_POST(self):
            body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
            kind = self.path.strip("/")
            answer.setdefault(kind, body.decode("utf-8", errors="replace"))
            self.send_response(204)
            self.end_headers()
            if kind in ("result", "error"):
                done.set()

        def log_message(self, *args):  # quiet: the test reports what matters
            pass

    return http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)


def run_page(page: str, mounts: Mapping[str, Path], timeout: float = TIMEOUT) -> dict:
    """Open http://127.0.0.1:PORT/`page` (a path under one of `mounts`, URL prefix -> folder) in
    headless Chromium and return the JSON the page POSTs to /result."""
    answer: dict = {}
    done = threading.Event()
    server = _server({"/node_modules/": NODE_MODULES, **mounts}, answer, done)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    profile = tempfile.mkdtemp(prefix="shadeonce-chromium-")
    log = open(os.path.join(profile, "stderr.log"), "w+b")
    url = f"http://127.0.0.1:{server.server_port}/{page.lstrip('/')}"
    try:
        try:
            process = subprocess.Popen([chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}", url],
                                       stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log)
        except OSError as err:
            raise BrowserError(f"chromium did not start: {err}") from None
        try:
            finished = done.wait(timeout)
            exited = process.poll()
        finally:
            process.terminate()
            try:
                process.wait(10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        if "error" in answer:
            raise BrowserError(f"{page}: the page reports: {answer['error']}")
        if not finished:
            log.seek(0)
            tail = " | ".join(log.read().decode(errors="replace").strip().splitlines()[-5:])
            why = f"chromium exited with status {exited}" if exited is not None else f"no answer in {timeout:.0f} s"
            raise BrowserError(f"{page}: {why}; chromium's last words: {tail or 'none'}")
        return json.loads(answer["result"])
    finally:
        server.shutdown()
        server.server_close()
        log.close()
        shutil.rmtree(profile, ignore_errors=True)
