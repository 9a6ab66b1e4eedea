"""One cast-server on 127.0.0.1 for the client tests: an ephemeral port, a temporary data
directory, stopped (and the directory removed) at the end."""

import os
import queue
import shutil
import subprocess
import sys
import tempfile
import threading


def server_binary(main):
    """The cast-server binary a test script runs against: its first argument when it is run as
    a script (`main`) and that is not an option (removed from sys.argv before unittest reads it),
    else $CAST_SERVER; None without either."""
    if main and len(sys.argv) > 1 and not sys.argv[1].startswith("-"):
        os.environ["CAST_SERVER"] = sys.argv.pop(1)
    return os.environ.get("CAST_SERVER")


class ServerProcess(object):
    """One cast-server on 127.0.0.1 with an ephemeral port and a temporary data directory."""

    def __init__(self, binary, token=None, extra=()):
        self.binary, self.token, self.extra = binary, token, list(extra)
        self.tmp = tempfile.mkdtemp(prefix="cast-client-test-")
        self.url = None
        self.process = None

    def start(self, timeout=30.0):
        args = [self.binary, "--host", "127.0.0.1", "--port", "0",
                "--data-dir", os.path.join(self.tmp, "data")]
        if self.token:
            args += ["--token", self.token]
        args += self.extra
        env = dict(os.environ)
        env.pop("CAST_TOKEN", None)
        self.log = open(os.path.join(self.tmp, "stderr.log"), "w+b")
        self.process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=self.log, env=env)
        lines = queue.Queue()
        threading.Thread(target=lambda: lines.put(self.process.stdout.readline()),
                         daemon=True).start()
        try:
            line = lines.get(timeout=timeout).decode("utf-8", "replace").strip()
        except queue.Empty:
            line = ""
        prefix = "cast-server: listening on "
        if not line.startswith(prefix):
            self.stop()
            raise RuntimeError("cast-server did not start (%r): %s" % (line, self.stderr()))
        self.url = line[len(prefix):]
        return self

    def stderr(self):
        self.log.seek(0)
        return self.log.read().decode("utf-8", "replace")

    def stop(self):
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self.process is not None:
            self.process.stdout.close()
            self.log.close()
        shutil.rmtree(self.tmp, ignore_errors=True)
