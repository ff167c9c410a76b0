#!/usr/bin/env python3
"""tools/serve_load.py — a bounded load test of `pandas serve` on 127.0.0.1 only.

    python3 tools/serve_load.py [--build build] [--model M --data DIR --cache C]
                                [--clients 8] [--requests 250] [--time-limit 300]

Starts `pandas serve --port 0` (a free loopback port), then CLIENTS threads, each with its own
editing session (its own state on the server): open the default source, encode the first pose,
fill the first part (or the first 10 % of the faces) as the mask, then REQUESTS masked partial
decodes with alpha sweeping [0, 1].  Every response must be 200 with exactly nv * 3 float32.
Prints the count of errors, the client-side latency p50 / p99 / max (request to last byte) and
the server's decode p50 / p99 (X-Decode-Ms), then stops the server.  Exit status 1 when any
request failed or the time limit was reached.  Without --model it uses the model that
`make test-web` trains (BUILD/web-test).  Sends traffic to 127.0.0.1 only; every loop is
bounded in count and time.
"""
import argparse
import http.client
import json
import os
import re
import subprocess
import sys
import threading
import time


def percentile(xs, p):
    if not xs:
        return float("nan")
    xs = sorted(xs)
    k = min(len(xs) - 1, max(0, int(round(p / 100.0 * (len(xs) - 1)))))
    return xs[k]


class Client:
    def __init__(self, port, deadline, token=None):
        self.port, self.deadline, self.token = port, deadline, token
        self.conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)

    def req(self, method, path, body=None):
        data = json.dumps(body).encode() if body is not None else None
        headers = {"Content-Type": "application/json"} if method == "POST" else {}
        if method == "POST" and data is None:
            data = b"{}"
        if self.token:
            headers["X-Pandas-Token"] = self.token
        self.conn.request(method, path, body=data, headers=headers)
        r = self.conn.getresponse()
        return r.status, r.read(), r.getheader("X-Decode-Ms")

    def start_job(self, path, body):
        """POST that starts a job; 503 (all job threads busy) is retried, at most 200 times."""
        for _ in range(200):
            st, b, _ = self.req("POST", path, body)
            if st != 503 or time.time() > self.deadline:
                break
            time.sleep(0.05)
        if st != 202:
            raise RuntimeError("%s: %d %s" % (path, st, b[:200]))
        return json.loads(b)

    def job(self, sid, jid):
        """Polls job jid through its session sid (the only one that may read it)."""
        while time.time() < self.deadline:
            st, b, _ = self.req("GET", "/api/s/%s/jobs/%s" % (sid, jid))
            j = json.loads(b)
            if j["state"] != "running":
                if j["state"] != "done":
                    raise RuntimeError("job %s: %s" % (jid, j.get("error")))
                return j["result"]
            time.sleep(0.05)
        raise RuntimeError("job %s: time limit" % jid)


def run_client(port, token, n, deadline, out, errors, lock):
    lat, dec = [], []
    try:
        c = Client(port, deadline, token)
        s = c.start_job("/api/sessions", {"source": "default"})
        sid = s["session"]
        c.job(sid, s["job"])
        st, b, _ = c.req("GET", "/api/s/" + sid)
        info = json.loads(b)
        nv, nf = info["nv"], info["nf"]
        st, b, _ = c.req("GET", "/api/info")
        gi = json.loads(b)
        j = c.start_job("/api/s/%s/codes" % sid, {"pose": gi["poses"][0]["id"]})
        code = c.job(sid, j["job"])["code"]
        faces = None
        if gi["parts"] and info.get("parts"):
            st, b, _ = c.req("POST", "/api/s/%s/fill" % sid, {"part": gi["parts"][-1]})
            if st == 200:
                faces = json.loads(b)["faces"] or None
        if not faces:
            faces = list(range(max(1, nf // 10)))
        for i in range(n):
            if time.time() > deadline:
                raise RuntimeError("time limit reached after %d requests" % i)
            body = {"op": "partial", "target": code, "alpha": (i % 101) / 100.0,
                    "mask": {"faces": faces}}
            t0 = time.perf_counter()
            st, b, ms = c.req("POST", "/api/s/%s/decode" % sid, body)
            lat.append(1e3 * (time.perf_counter() - t0))
            if st != 200 or len(b) != 12 * nv:
                with lock:
                    errors.append("decode %d: status %d, %d bytes" % (i, st, len(b)))
            elif ms:
                dec.append(float(ms))
        c.req("POST", "/api/s/%s/close" % sid)
    except Exception as e:  # a failed client counts its missing requests as errors
        with lock:
            errors.append("client: %s" % e)
            errors.extend(["not sent"] * (n - len(lat)))
    with lock:
        out[0].extend(lat)
        out[1].extend(dec)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--model")
    ap.add_argument("--data")
    ap.add_argument("--source")
    ap.add_argument("--cache")
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--requests", type=int, default=250)
    ap.add_argument("--time-limit", type=float, default=300)
    a = ap.parse_args()
    pandas = os.path.join(a.build, "pandas")
    wt = os.path.join(a.build, "web-test")
    model = a.model or os.path.join(wt, "model.safetensors")
    data = a.data or (None if a.source else os.path.join(wt, "data"))
    cache = a.cache if a.cache is not None else os.path.join(wt, "cache")
    if not os.path.exists(model):
        print("serve_load: no model %s (run make test-web first, or give --model)" % model,
              file=sys.stderr)
        return 2
    cmd = [pandas, "serve", "--model", model, "--port", "0", "--quiet", "--cache", cache,
           "--max-sessions", str(max(16, a.clients + 1))]
    if data:
        cmd += ["--data", data]
    if a.source:
        cmd += ["--source", a.source]
    srv = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    try:
        line = srv.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/(?:\?token=([0-9a-f]+))?", line)
        if not m:
            print("serve_load: the server printed %r" % line, file=sys.stderr)
            return 1
        port, token = int(m.group(1)), m.group(2)
        deadline = time.time() + a.time_limit
        out, errors, lock = ([], []), [], threading.Lock()
        t0 = time.time()
        th = [threading.Thread(target=run_client,
                               args=(port, token, a.requests, deadline, out, errors, lock))
              for _ in range(a.clients)]
        for t in th:
            t.start()
        for t in th:
            t.join(max(1.0, deadline - time.time() + 5))
        wall = time.time() - t0
        lat, dec = out
        total = a.clients * a.requests
        print("serve_load: %d clients x %d decodes: %d answered, %d errors, %.1f s wall"
              % (a.clients, a.requests, len(lat), len(errors), wall))
        print("  round trip (client) p50 %.2f ms  p99 %.2f ms  max %.2f ms"
              % (percentile(lat, 50), percentile(lat, 99), max(lat) if lat else float("nan")))
        print("  server decode       p50 %.3f ms  p99 %.3f ms"
              % (percentile(dec, 50), percentile(dec, 99)))
        for e in errors[:5]:
            print("  error: %s" % e)
        return 0 if not errors and len(lat) == total else 1
    finally:
        srv.terminate()
        try:
            srv.wait(10)
        except subprocess.TimeoutExpired:
            srv.kill()


if __name__ == "__main__":
    sys.exit(main())
