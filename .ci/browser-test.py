#!/usr/bin/env python3
"""Browser tests of `preyswarm view`, live and replayed, in headless Chromium.

Drives Debian's chromium through chromedriver's WebDriver API (standard library only),
checks through the page itself what a person would see, saves screenshots to
target/browser-test/, and reports the frame rate at 100 robots. With --readme-screenshot, it only remakes the
README's docs/viewer.png and docs/viewer-heat.png.
"""
import base64
import csv
import json
import math
import re
import os
import select
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "preyswarm")
OUT = os.path.join(ROOT, "target", "browser-test")
CHROME_ARGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run", "--window-size=1500,1100"]
results = []


def check(name, ok, detail=""):
    results.append((name, bool(ok)))
    print(("ok   " if ok else "FAIL ") + name + (f" ({detail})" if detail else ""), flush=True)


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def http(method, url, body=None, timeout=10, headers=None):
    req = urllib.request.Request(url, data=body, method=method, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def wait_for(fn, timeout=15.0, every=0.1):
    end = time.time() + timeout
    while time.time() < end:
        try:
            v = fn()
            if v:
                return v
        except Exception:
            pass
        time.sleep(every)
    return None


class Viewer:
    def __init__(self, *args):
        self.port = free_port()
        self.proc = subprocess.Popen([BIN, "view", *args, "--port", str(self.port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        if "http://127.0.0.1:" not in line:
            raise RuntimeError("viewer did not start: " + line + self.proc.stderr.read())
        self.url = f"http://127.0.0.1:{self.port}/"
        page = http("GET", self.url)[1].decode()
        m = re.search(r'name="preyswarm-token" content="([0-9a-f]+)"', page)
        self.token = m.group(1) if m else ""

    def control(self, body, headers=None):
        """A control as the viewer's own page sends it (unless headers say otherwise)."""
        h = {"Content-Type": "application/json", "X-Preyswarm-Token": self.token}
        h.update(headers or {})
        return http("POST", self.url + "api/control", body, headers={k: v for k, v in h.items() if v is not None})

    def stop(self):
        self.proc.kill()
        self.proc.wait()


class Browser:
    def __init__(self):
        self.port = free_port()
        self.proc = subprocess.Popen(["chromedriver", f"--port={self.port}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.base = f"http://127.0.0.1:{self.port}"
        wait_for(lambda: http("GET", self.base + "/status")[0] == 200)
        self.profile = tempfile.mkdtemp(prefix="preyswarm-chrome-")
        caps = {"capabilities": {"alwaysMatch": {"browserName": "chrome", "goog:chromeOptions": {
            "binary": "/usr/bin/chromium", "args": CHROME_ARGS + [f"--user-data-dir={self.profile}"]}}}}
        status, body = http("POST", self.base + "/session", json.dumps(caps).encode(), timeout=60)
        if status != 200:
            raise RuntimeError("no browser session: " + body.decode(errors="replace"))
        self.session = json.loads(body)["value"]["sessionId"]

    def cmd(self, method, path, payload=None):
        status, body = http(method, f"{self.base}/session/{self.session}{path}", None if payload is None else json.dumps(payload).encode(), timeout=60)
        v = json.loads(body)["value"] if body else None
        if status != 200:
            raise RuntimeError(f"{path}: {v}")
        return v

    def get(self, url):
        self.cmd("POST", "/url", {"url": url})

    def js(self, script):
        return self.cmd("POST", "/execute/sync", {"script": script, "args": []})

    def click(self, css):
        el = self.cmd("POST", "/element", {"using": "css selector", "value": css})
        self.cmd("POST", f"/element/{list(el.values())[0]}/click", {})

    def screenshot(self, name):
        os.makedirs(OUT, exist_ok=True)
        png = base64.b64decode(self.cmd("GET", "/screenshot"))
        path = os.path.join(OUT, name)
        with open(path, "wb") as f:
            f.write(png)
        return path

    def quit(self):
        try:
            http("DELETE", f"{self.base}/session/{self.session}")
        finally:
            self.proc.kill()


def ps(b, field):
    return b.js(f"return window.preyswarm ? window.preyswarm.{field} : null;")


def live_tests(b):
    v = Viewer("--preset", "thesis-efficiency", "--seed", "3")
    try:
        b.get(v.url)
        n = wait_for(lambda: ps(b, "robotsDrawn") == 4 and 4)
        check("live: the page draws the 4 robots of the preset", n == 4, f"drawn {ps(b, 'robotsDrawn')}")
        t1 = ps(b, "time")
        time.sleep(2.0)
        t2 = ps(b, "time")
        check("live: simulated time advances", t2 > t1 + 0.5, f"{t1} -> {t2}")
        b.click("#play")
        wait_for(lambda: ps(b, "playing") is False)
        t3 = ps(b, "time")
        time.sleep(1.5)
        t4 = ps(b, "time")
        check("live: pause stops simulated time", t3 == t4 and ps(b, "playing") is False, f"{t3} -> {t4}")
        b.click("#step")
        t5 = wait_for(lambda: ps(b, "time") > t4 and ps(b, "time"))
        check("live: a single step advances 0.1 s", t5 is not None and abs(t5 - t4 - 0.1) < 1e-6, f"{t4} -> {t5}")
        b.js("window.preyswarm.clickRobot(1);")
        d = wait_for(lambda: b.js("return document.getElementById('details').textContent;") or None)
        check("live: clicking a robot shows its traits, state and log", d and "Mind2" in d and "traits" in d and "event log" in d, (d or "")[:60])
        b.screenshot("live.png")
        b.js("document.getElementById('robots').value = 10; document.getElementById('rule').value = 'fdr'; document.getElementById('seed').value = 9;")
        b.click("#restart")
        n = wait_for(lambda: ps(b, "robotsDrawn") == 10 and 10)
        check("live: restart with 10 robots, FDR and a new seed", n == 10 and b.js("return document.getElementById('rule').value;") == "fdr")
        rules = b.js("return Array.from(document.getElementById('rule').options).map(o => o.value).join(',');")
        check("live: the rule menu offers every leaving rule", rules == "vdr,fdr,constant,history-totals,history-mean-time,time-threshold,time-threshold-adaptive,response-threshold,argos", rules)
        b.click("#play")
        b.js("var s = document.getElementById('speed'); s.value = 'max'; s.dispatchEvent(new Event('change'));")
        t6 = ps(b, "time")
        time.sleep(2.0)
        check("live: as fast as possible runs faster than real time", ps(b, "time") - t6 > 20, f"{t6} -> {ps(b, 'time')}")
        b.js("var s = document.getElementById('speed'); s.value = '1'; s.dispatchEvent(new Event('change'));")
        b.js("window.preyswarm.clickRobot(0);")
        time.sleep(0.5)
        b.screenshot("live-busy.png")
        # The server itself: bad requests get errors, files outside the assets are never served,
        # many pages at once are served, and a stalled client does not stop the simulation.
        check("server: path traversal is refused", http("GET", v.url + "../../etc/passwd")[0] == 404 and http("GET", v.url + "%2e%2e/Cargo.toml")[0] == 404)
        check("server: a malformed control gets 400", v.control(b"{not json")[0] == 400)
        check("server: an unknown action gets 400", v.control(b'{"action":"fly"}')[0] == 400)
        check("server: an oversized body gets 413", v.control(b"x" * 10000)[0] == 413)
        pause = b'{"action":"pause"}'
        check("security: a control without the page's token gets 403", v.control(pause, {"X-Preyswarm-Token": None})[0] == 403)
        check("security: a text/plain control from another origin gets 403",
              v.control(pause, {"Content-Type": "text/plain", "Origin": "http://evil.example", "X-Preyswarm-Token": None})[0] == 403)
        check("security: another origin gets 403 even with JSON and the token", v.control(pause, {"Origin": "http://evil.example"})[0] == 403)
        check("security: a foreign Host (DNS rebinding) gets 403",
              http("GET", v.url + "api/state", headers={"Host": f"evil.example:{v.port}"})[0] == 403
              and http("GET", v.url, headers={"Host": f"evil.example:{v.port}"})[0] == 403)
        check("server: a bad robot index gets 400", http("GET", v.url + "api/robot?i=abc")[0] == 400)
        codes = []
        threads = [threading.Thread(target=lambda: codes.append(http("GET", v.url + "api/state")[0])) for _ in range(30)]
        [t.start() for t in threads]
        [t.join() for t in threads]
        check("server: 30 pages polling at once are all served", codes.count(200) == 30, str(codes.count(200)))
        stalled = socket.create_connection(("127.0.0.1", v.port))
        stalled.sendall(b"GET /api/state HTTP/1.1\r\nHost: x\r\n")  # never finished, never read
        s1 = json.loads(http("GET", v.url + "api/state")[1])["time"]
        time.sleep(1.0)
        s2 = json.loads(http("GET", v.url + "api/state")[1])["time"]
        check("server: a stalled client does not stop the simulation", s2 > s1, f"{s1} -> {s2}")
        stalled.close()
        check("server: a 300 MB header is refused (431) after its first 16 KiB", huge_header(v) == 431)
        check("server: still serving after the huge header", http("GET", v.url + "api/state")[0] == 200)
    finally:
        v.stop()


def huge_header(v):
    """Sends a request whose header would be 300 MB, and returns the status the server
    answers with once it stops reading (the server must not read it whole)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 64 << 10)  # so sending waits on the server
    s.settimeout(10)
    s.connect(("127.0.0.1", v.port))
    s.sendall(f"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1:{v.port}\r\nX-Big: ".encode())
    chunk, sent, reply = b"a" * (64 << 10), 0, b""
    try:
        while sent < 300 << 20 and b"\r\n" not in reply:
            if select.select([s], [], [], 0)[0]:
                reply += s.recv(4096)  # the server has answered: stop sending
                continue
            s.sendall(chunk)
            sent += len(chunk)
        while b"\r\n" not in reply:
            more = s.recv(4096)
            if not more:
                break
            reply += more
    except OSError:
        pass  # the server closed: the rest was never read
    s.close()
    print(f"    (sent {sent >> 20} MB of header before the server closed)")
    return int(reply.split(b" ")[1]) if reply.startswith(b"HTTP/1.1 ") else None


def foreign_page_test(b):
    """A page of another origin, open in the same browser, cannot drive the viewer."""
    v = Viewer("--preset", "thesis-efficiency")
    d = tempfile.mkdtemp(prefix="preyswarm-foreign-")
    with open(os.path.join(d, "index.html"), "w") as f:
        f.write(f"""<!doctype html><script>
window.tries = [];
for (const type of ["text/plain", "application/json"]) {{
  fetch("{v.url}api/control", {{ method: "POST", mode: "no-cors", headers: {{ "Content-Type": type }},
    body: JSON.stringify({{ action: "pause" }}) }}).then(r => tries.push(type + " " + r.type), e => tries.push(type + " " + e));
}}
const form = document.createElement("form");
form.method = "POST"; form.action = "{v.url}api/control"; form.enctype = "text/plain"; form.target = "sink";
const i = document.createElement("input"); i.name = '{{"action":"pause","x":"'; i.value = '"}}'; form.appendChild(i);
const frame = document.createElement("iframe"); frame.name = "sink"; document.body.appendChild(frame);
document.body.appendChild(form); form.submit();
</script>""")
    port = free_port()
    site = subprocess.Popen([sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1", "--directory", d],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: http("GET", f"http://127.0.0.1:{port}/")[0] == 200)
        before = json.loads(http("GET", v.url + "api/state")[1])
        b.get(f"http://127.0.0.1:{port}/")
        n = wait_for(lambda: len(b.js("return window.tries || [];")) == 2 and 2)
        time.sleep(1.0)
        after = json.loads(http("GET", v.url + "api/state")[1])
        check("security: a page of another origin cannot pause the viewer",
              n == 2 and before["playing"] and after["playing"] and after["time"] > before["time"],
              f"tries {b.js('return window.tries;')}, playing {after['playing']}")
    finally:
        site.kill()
        site.wait()
        v.stop()


def busy_server_test(b):
    """One request for a huge amount of work does not take the server."""
    v = Viewer("--preset", "thesis-efficiency", "--set", "colony.robots=2000", "--set", "arena.radius=12",
               "--set", "prey.outer_radius=11.5", "--set", "prey.rate=0.1")
    try:
        check("server: a step of 100000 cycles on 2000 robots is taken", v.control(b'{"action":"step","cycles":100000}')[0] == 200)
        time.sleep(0.5)
        t0 = time.time()
        codes = [http("GET", v.url + p, timeout=5)[0] for p in ("", "api/state", "api/history?since=0", "api/robot?i=0")]
        dt = time.time() - t0
        check("server: while it works, the page and the API answer at once", codes == [200] * 4 and dt < 2.0, f"{codes} in {dt:.2f} s")
    finally:
        v.stop()


def symlink_replay_test(b):
    """A replay directory with a link in it is refused, and the link's target never served."""
    d = tempfile.mkdtemp(prefix="preyswarm-link-")
    subprocess.run([BIN, "run", "--preset", "thesis-control", "--set", "run.duration=60", "--record", "-q", "--out", d], check=True)
    os.remove(os.path.join(d, "events.csv"))
    os.symlink("/etc/passwd", os.path.join(d, "events.csv"))
    p = subprocess.run([BIN, "view", "--replay", d, "--port", str(free_port())], capture_output=True, text=True, timeout=20)
    check("security: a symlink in a replay directory is refused", p.returncode != 0 and "refused" in p.stderr and "root:" not in p.stdout + p.stderr,
          p.stderr.strip()[:120])


def fps_test(b):
    v = Viewer("--preset", "thesis-efficiency", "--set", "colony.robots=100", "--set", "arena.radius=3", "--set", "prey.outer_radius=2.8", "--set", "prey.rate=0.1")
    try:
        b.get(v.url)
        n = wait_for(lambda: ps(b, "robotsDrawn") == 100 and 100)
        check("fps: the page draws 100 robots", n == 100)
        time.sleep(4.0)
        fps = ps(b, "fps")
        ms = ps(b, "drawMs")
        print(f"measured: {fps:.0f} frames per second at 100 robots in headless Chromium (last frame drawn in {ms:.1f} ms)", flush=True)
        b.screenshot("live-100-robots.png")
    finally:
        v.stop()


HEAT_PIXEL = """
    const c = document.getElementById('arena'), g = c.getContext('2d'), R = arguments[0];
    const s = (c.width / 2 - 8) / R, cx = c.width / 2, cy = c.height / 2;
    return Array.from(g.getImageData(Math.round(cx + arguments[1] * s), Math.round(cy - arguments[2] * s), 1, 1).data);
"""


def heat_pixel(b, radius, x, y):
    """The arena canvas's pixel [r, g, b, a] at (x, y) m."""
    return b.cmd("POST", "/execute/sync", {"script": HEAT_PIXEL, "args": [radius, x, y]})


def large_colony_test(b):
    """100,000 robots at the thesis's density: a heat map, at 20 frames per second or more."""
    v = Viewer("--preset", "thesis-efficiency", "--thesis-density", "100000", "--threads", "2", "--seed", "4")
    try:
        state = json.loads(http("GET", v.url + "api/state")[1])
        radius, nest = state["arena"]["radius"], state["arena"]["nest"]
        b.get(v.url)
        n = wait_for(lambda: ps(b, "heatRobots") == 100000 and 100000, timeout=30)
        check("large: 100,000 robots come as a heat map that counts each of them",
              n == 100000 and ps(b, "robotsDrawn") == 0 and state["robots"] == [] and state["count"] == 100000)
        # At first every robot rests in the nest: grey there (#999999 over white), nothing
        # drawn between the nest and the prey annulus.
        centre, between = heat_pixel(b, radius, nest * 0.3, 0.0), heat_pixel(b, radius, 0.0, -(nest * 1.25))
        grey = abs(centre[0] - centre[1]) < 6 and abs(centre[1] - centre[2]) < 6 and centre[0] < 200
        floor = between[0] >= 250 and between[2] >= 200  # the floor under the nest's light
        check("large: the resting colony is drawn grey in the nest and the floor empty beside it",
              grey and floor, f"{centre} {between}")
        time.sleep(4.0)
        fps = ps(b, "fps")
        print(f"measured: {fps:.0f} frames per second at 100,000 robots in headless Chromium "
              f"(last frame drawn in {ps(b, 'drawMs'):.1f} ms)", flush=True)
        check("large: the page draws 100,000 robots at 20 frames per second or more", fps >= 20, f"{fps:.1f} fps")
        bars = b.js("return document.getElementById('bars-title').textContent;")
        check("large: P_l is drawn as a histogram of the colony", "each bin of P_l" in bars, bars)
        b.js(f"window.preyswarm.clickAt({nest * 0.5}, 0);")
        d = wait_for(lambda: b.js("return document.getElementById('details').textContent;") or None)
        near = json.loads(http("GET", v.url + f"api/robot?i={ps(b, 'selected')}")[1])
        check("large: clicking a point shows the robot nearest it",
              d and d.startswith(near["name"] + ":") and math.hypot(near["x"] - nest * 0.5, near["y"]) < 0.05 * nest, (d or "")[:60])
        b.screenshot("live-100000-robots.png")
    finally:
        v.stop()


def recording_frames(path):
    """Each frame of a trajectory.bin, read here from the bytes as crates/sim/src/record.rs
    lays them out: (cycle, robots' (x, y, state), prey's (x, y))."""
    import struct
    with open(path, "rb") as f:
        buf = f.read()
    n, count, _per = struct.unpack_from("<3I", buf, 8)
    at = 8 + 12 + 6 * 4
    for _ in range(n):
        at += 1 + buf[at]
    for _ in range(count):
        cycle, _app, _ret, p = struct.unpack_from("<3IH", buf, at)
        at += 14
        robots = [list(struct.unpack_from("<ff", buf, at + 14 * i)) + [buf[at + 14 * i + 10]] for i in range(n)]
        at += 14 * n
        prey = [list(struct.unpack_from("<ff", buf, at + 8 * q)) for q in range(p)]
        at += 8 * p
        yield cycle, robots, prey


def searching_in_recording(path, second):
    """(robots searching, retrieving or depositing; prey) in the frame of a trajectory.bin at
    this second."""
    for cycle, robots, prey in recording_frames(path):
        if cycle == round(second * 10):
            return sum(1 <= r[2] <= 3 for r in robots), len(prey)
    return None


def frame_in_recording(path, k):
    """Frame k of a trajectory.bin: its robots' (x, y, state) and its prey's (x, y)."""
    for j, (_cycle, robots, prey) in enumerate(recording_frames(path)):
        if j == k:
            return robots, prey
    return None


def large_replay_test(b):
    """A recording of 12,000 robots plays back as a heat map, each frame read when shown;
    its summary.json lists no robots (above 10,000), so a robot's traits come from
    robot_summary.csv."""
    d = tempfile.mkdtemp(prefix="preyswarm-replay-large-")
    subprocess.run([BIN, "run", "--preset", "thesis-efficiency", "--thesis-density", "12000", "--set", "run.duration=60",
                    "--record", "-q", "--threads", "2", "--out", d], check=True)
    v = Viewer("--replay", d)
    try:
        b.get(v.url)
        n = wait_for(lambda: ps(b, "heatRobots") == 12000 and 12000, timeout=30)
        check("replay: a recording of 12,000 robots is drawn as a heat map of all of them", n == 12000 and ps(b, "robotsDrawn") == 0)
        b.click("#play")
        b.js("var t = document.getElementById('timeline'); t.value = 100; t.dispatchEvent(new Event('input'));")
        t = ps(b, "time")
        # Frame 100's robots, asked for alone, drawn as a heat map of all of them.
        shown = wait_for(lambda: ps(b, "frameShown") == 100 and ps(b, "heatRobots"), timeout=20)
        check("replay: a large recording's frame is fetched alone when shown, and drawn whole", shown == 12000, str(shown))
        # The searching robots shown at 50 s against the recording itself.
        shown = b.js("return history.find(r => r[0] === 50);")
        expect = searching_in_recording(os.path.join(d, "trajectory.bin"), 50.0)
        check("replay: scrubbing a large recording jumps there, and the chart counts its searchers",
              abs(t - 50.0) < 1e-6 and shown[1:] == list(expect) and 0 < expect[0] < 12000, f"t {t}, {shown} against {expect}")
        b.js("window.preyswarm.clickAt(0, 0);")
        dd = wait_for(lambda: b.js("return document.getElementById('details').textContent;") or None)
        dd = wait_for(lambda: (lambda t: t if "event log so far" in t else None)(b.js("return document.getElementById('details').textContent;")))
        check("replay: clicking a large recording shows the nearest robot's log so far", dd and "event log so far" in dd, (dd or "")[:60])
        # Its traits, as robot_summary.csv gives them, once the server has looked them up.
        name = dd.split(":")[0]
        with open(os.path.join(d, "robot_summary.csv")) as f:
            row = next(r for r in csv.DictReader(f) if r["robot"] == name)
        want = f"front gain {float(row['front_gain']):.3f}, offset {float(row['front_offset']):.1f}"
        dd = wait_for(lambda: (lambda t: t if "traits:" in t else None)(b.js("return document.getElementById('details').textContent;")))
        check("replay: clicking a robot of a recording above 10,000 robots shows its traits from robot_summary.csv",
              dd and want in dd, f"{(dd or '')[:160]} against {want}")
    finally:
        v.stop()


def replay_tests(b):
    d = tempfile.mkdtemp(prefix="preyswarm-replay-")
    subprocess.run([BIN, "run", "--preset", "thesis-efficiency", "--set", "run.duration=300", "--record", "-q", "--out", d], check=True)
    v = Viewer("--replay", d)
    try:
        b.get(v.url)
        n = wait_for(lambda: ps(b, "robotsDrawn") == 4 and 4)
        check("replay: the page draws the 4 recorded robots", n == 4 and ps(b, "mode") == "replay")
        t1 = ps(b, "time")
        time.sleep(1.5)
        t2 = ps(b, "time")
        check("replay: playback advances", t2 > t1, f"{t1} -> {t2}")
        b.click("#play")
        t3 = ps(b, "time")
        time.sleep(1.0)
        check("replay: pause stops playback", ps(b, "time") == t3)
        b.js("var t = document.getElementById('timeline'); t.value = 400; t.dispatchEvent(new Event('input'));")
        t4 = ps(b, "time")
        check("replay: scrubbing the timeline jumps to that moment", abs(t4 - 200.0) < 1e-6, f"time {t4}")
        # Its robots and prey come when the page has fetched that frame alone: those of
        # trajectory.bin's frame 400, read here from the file.
        wait_for(lambda: ps(b, "frameShown") == 400)
        drawn = b.js("return [state.robots.map(r => [r.x, r.y, r.s]), state.prey];")
        want = frame_in_recording(os.path.join(d, "trajectory.bin"), 400)
        check("replay: the frame shown is the recording's, fetched alone", drawn == list(want) and len(want[0]) == 4, f"{drawn[0][:1]} against {want[0][:1]}")
        # ν shown is the logs' retrievals over duty time by then, computed here from events.csv.
        ret, duty, open_at = 0, 0.0, {}
        with open(os.path.join(d, "events.csv")) as f:
            for line in f.read().splitlines()[1:]:
                t, robot, event = line.split(",")
                t = float(t)
                if t > t4:
                    continue
                if event == "exit":
                    open_at[robot] = t
                else:
                    duty += t - open_at.pop(robot, t)
                    ret += event == "retrieval"
        duty += sum(t4 - t for t in open_at.values())
        expect = "–" if duty == 0 else f"{3600 * ret / duty:.2f}"
        shown = b.js("return document.getElementById('nu').textContent;")
        check("replay: ν at that moment is the logs' retrievals over duty time", shown == expect, f"{shown} vs {expect}")
        b.js("window.preyswarm.clickRobot(0);")
        dd = wait_for(lambda: (lambda t: t if "event log so far" in t else None)(b.js("return document.getElementById('details').textContent;")))
        check("replay: clicking a robot shows its traits and log so far", dd and "Mind1" in dd and "traits:" in dd, (dd or "")[:80])
        # The log shown is Mind1's rows of events.csv up to the moment shown, which the page
        # asked the server for alone.
        with open(os.path.join(d, "events.csv")) as f:
            rows = [l.split(",") for l in f.read().splitlines()[1:]]
        want = [f"{float(t):.1f} s  {e}" for t, r, e in rows if r == "Mind1" and float(t) <= t4]
        shown = (dd or "").split("event log so far")[-1].split("\n")[1:]
        check("replay: a clicked robot's log is its rows of events.csv so far", shown == want and len(want) > 0, f"{shown[:3]} against {want[:3]}")
        b.screenshot("replay.png")
        check("replay: no file outside the recording is served", http("GET", v.url + "replay/../events.csv")[0] == 404 and http("GET", v.url + "api/state")[0] == 404)
        asked = b.js("return performance.getEntriesByType('resource').map(e => new URL(e.name).pathname);")
        check("replay: the page never asks for the whole events.csv", asked and "/replay/events" in asked and not any(a.endswith(".csv") for a in asked), str(asked))
        check("replay: the page asks for frames one at a time, never for the whole trajectory.bin",
              "/replay/frame" in asked and not any(a.endswith(".bin") for a in asked) and http("GET", v.url + "replay/trajectory.bin")[0] == 404, str(asked))
    finally:
        v.stop()


PATCH_PIXELS = """
    const c = document.getElementById('arena'), g = c.getContext('2d');
    const R = 1.2, s = (c.width / 2 - 8) / R, cx = c.width / 2, cy = c.height / 2;
    const px = (x, y) => Array.from(g.getImageData(Math.round(cx + x * s), Math.round(cy - y * s), 1, 1).data);
    const green = p => p[1] > p[0] + 8 && p[1] > p[2];
    let east = 0, west = 0;
    for (const r of [0.6, 0.7, 0.8, 0.9, 1.0]) for (const a of [-0.2, -0.1, 0.1, 0.2]) {
      east += green(px(r * Math.cos(a), r * Math.sin(a)));
      west += green(px(-r * Math.cos(a), r * Math.sin(a)));
    }
    return [east, west];
"""


def patch_pixels(b):
    """Green-tinted pixels on rings of the annulus [east, west]: east lies in the moving
    patch's sector (its middle starts at 0° and turns 0.05°/s), west does not."""
    return b.js(PATCH_PIXELS)


def moving_patch_test(b):
    v = Viewer("--preset", "moving-patch", "--seed", "2")
    try:
        b.get(v.url)
        wait_for(lambda: ps(b, "robotsDrawn") == 4 and 4)
        b.click("#play")
        wait_for(lambda: ps(b, "playing") is False)
        shade = patch_pixels(b)
        check("live: the moving patch is drawn where prey appear more", shade and shade[0] >= 15 and shade[1] == 0, str(shade))
        b.screenshot("moving-patch.png")
    finally:
        v.stop()


def rate_test(b):
    v = Viewer("--preset", "change-rate-up", "--seed", "2", "--set", "prey.schedule=[{ from = 8.0, rate = 0.02 }]")
    try:
        b.get(v.url)
        wait_for(lambda: ps(b, "robotsDrawn") == 4 and 4)
        rate = lambda: b.js("return document.getElementById('rate-now').textContent;")
        early = wait_for(lambda: ps(b, "time") is not None and ps(b, "time") < 8 and rate())
        late = wait_for(lambda: ps(b, "time") is not None and ps(b, "time") >= 9 and rate(), timeout=20.0)
        check("live: the prey rate shown steps when the schedule says", early == "0.0060" and late == "0.0200", f"{early} then {late}")
    finally:
        v.stop()


def replay_patch_test(b):
    d = tempfile.mkdtemp(prefix="preyswarm-replay-patch-")
    subprocess.run([BIN, "run", "--preset", "moving-patch", "--set", "run.duration=300", "--set",
                    "prey.schedule=[{ from = 100.0, rate = 0.02 }]", "--record", "-q", "--out", d], check=True)
    v = Viewer("--replay", d)
    try:
        b.get(v.url)
        wait_for(lambda: ps(b, "robotsDrawn") == 4 and 4)
        b.click("#play")
        seen = []
        for frame in (100, 300):  # 50 s and 150 s: one frame every 0.5 s
            b.js(f"var t = document.getElementById('timeline'); t.value = {frame}; t.dispatchEvent(new Event('input'));")
            time.sleep(0.3)
            seen.append(b.js("return document.getElementById('rate-now').textContent;"))
        green = patch_pixels(b)
        check("replay: the prey rate steps at its second and the moving patch is drawn",
              seen == ["0.0060", "0.0200"] and green and green[0] >= 15 and green[1] == 0, f"{seen} {green}")
    finally:
        v.stop()


def readme_screenshot(b):
    """The README's picture: a busy moment of a live run, one robot selected."""
    v = Viewer("--preset", "thesis-efficiency", "--seed", "3", "--set", "prey.rate=0.02")
    try:
        b.get(v.url)
        wait_for(lambda: ps(b, "robotsDrawn") == 4)
        b.js("var s = document.getElementById('speed'); s.value = '200'; s.dispatchEvent(new Event('change'));")
        wait_for(lambda: ps(b, "time") >= 700, timeout=60)
        b.js("var s = document.getElementById('speed'); s.value = '1'; s.dispatchEvent(new Event('change'));")
        b.js("window.preyswarm.clickRobot(2);")
        time.sleep(1.0)
        path = b.screenshot("viewer.png")
        os.replace(path, os.path.join(ROOT, "docs", "viewer.png"))
    finally:
        v.stop()
    # And a large colony's heat map, half a minute in.
    v = Viewer("--preset", "thesis-efficiency", "--thesis-density", "100000", "--threads", "2", "--seed", "4")
    try:
        b.get(v.url)
        wait_for(lambda: ps(b, "time") >= 30, timeout=120)
        b.js(f"window.preyswarm.clickAt({0.0}, {0.0});")
        time.sleep(1.0)
        path = b.screenshot("viewer-heat.png")
        os.replace(path, os.path.join(ROOT, "docs", "viewer-heat.png"))
    finally:
        v.stop()


def main():
    if not os.path.exists(BIN):
        print("build first: cargo build --release", file=sys.stderr)
        return 2
    b = Browser()
    if "--readme-screenshot" in sys.argv:
        try:
            readme_screenshot(b)
        finally:
            b.quit()
        print("wrote docs/viewer.png and docs/viewer-heat.png")
        return 0
    try:
        for t in (live_tests, large_colony_test, large_replay_test, moving_patch_test, rate_test, replay_tests, replay_patch_test, foreign_page_test, busy_server_test, symlink_replay_test, fps_test):
            try:
                t(b)
            except Exception as e:  # a broken test is a failure, not a crash of the suite
                check(t.__name__ + " ran to the end", False, repr(e))
    finally:
        b.quit()
    passed = sum(1 for _, ok in results if ok)
    failed = len(results) - passed
    print(f"screenshots in {OUT}")
    print(f"browser: {passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
