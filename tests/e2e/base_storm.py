"""The base station's map page server under a storm of malformed requests.
Called by base_storm.sh: BUILD TMP (the program is BUILD/ripwatch-base, or
$STORM_BASE). Starts ripwatch-base --http with a small MBTiles file and a
unit port nobody listens on, warms it up with normal requests, then for
STORM_S seconds several threads send random bytes, broken request lines,
bad methods and versions, huge and countless headers, long URLs, path
traversal (plain, encoded, NUL), bad tiles and grids, bad acknowledges
(no header, bad fields, big, chunked, lying Content-Length, multipart),
settings writes (no header, wrong or long token, bad values),
pipelined requests, slowloris connections, event streams opened and dropped,
and connections closed mid-response. Checks: the server lives throughout;
every answer to a bad request is a 4xx (505 for an HTTP version it does not
speak, 503 when full), never a file outside its fixed table; afterwards the
state answers within 1 s, the threads and the resident memory are back near
the warm-up's, the per-address connection limit holds, and SIGTERM stops it
within 3 s with event streams open. Prints one "ok:"/"FAIL:" line a check
and "N passed, M failed" (tests/e2e/lib.sh's shape); exits 1 on failure."""
import http.client, json, os, random, re, signal, socket, sqlite3, subprocess, sys, threading, time

from checks import check, finish, free_port  # tests/e2e/checks.py

B, T = sys.argv[1], sys.argv[2]
BIN = os.environ.get("STORM_BASE", B + "/ripwatch-base")
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
WEB = os.path.join(ROOT, "tools/base/web")
LEAFLET = "/usr/share/javascript/leaflet"
STORM_S = float(os.environ.get("STORM_S", "8"))
RSS_SLACK_KB = int(float(os.environ.get("STORM_RSS_MB", "4")) * 1024)
random.seed(int(os.environ.get("STORM_SEED", "7")))


UNIT_PORT, HP = free_port(), free_port()  # nobody listens on UNIT_PORT: the link is down

# ---- the tiles: z0 and z1, each blob naming its own z/x/row -------------------
TILES = T + "/storm.mbtiles"
db = sqlite3.connect(TILES)
db.execute("CREATE TABLE metadata (name text, value text)")
db.execute("CREATE TABLE tiles (zoom_level integer, tile_column integer, tile_row integer, tile_data blob)")
db.executemany("INSERT INTO metadata VALUES (?, ?)",
               [("name", "storm"), ("format", "png"), ("minzoom", "0"), ("maxzoom", "1"),
                ("bounds", "-180,-85,180,85")])
for z, x, r in [(0, 0, 0), (1, 0, 0), (1, 0, 1), (1, 1, 0), (1, 1, 1)]:
    db.execute("INSERT INTO tiles VALUES (?, ?, ?, ?)", (z, x, r, b"\x89PNG tile %d/%d/%d" % (z, x, r)))
db.commit()
db.close()

# the fixed table's contents: the only bodies a 200 may carry
KNOWN = set()
for d, names in ((WEB, ("index.html", "app.js", "style.css")),
                 (LEAFLET, ("leaflet.js", "leaflet.css", "images/layers.png", "images/layers-2x.png",
                            "images/marker-icon.png", "images/marker-icon-2x.png",
                            "images/marker-shadow.png"))):
    for n in names:
        with open(os.path.join(d, n), "rb") as f:
            KNOWN.add(f.read())

TOKEN = b"storm-token-0123456789"
with open(T + "/token", "wb") as f:
    f.write(TOKEN + b"\n")
err = open(T + "/base.err", "w")
base = subprocess.Popen([BIN, "--port", "tcp:127.0.0.1:%d" % UNIT_PORT, "--http", "127.0.0.1:%d" % HP,
                         "--web", WEB, "--tiles", TILES, "--settings-token-file", T + "/token"], stdout=open(T + "/base.out", "w"), stderr=err)
PID = base.pid


def status():
    """(VmRSS kB, threads) of the server."""
    rss = th = -1
    try:
        with open("/proc/%d/status" % PID) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    rss = int(line.split()[1])
                elif line.startswith("Threads:"):
                    th = int(line.split()[1])
    except OSError:  # gone
        pass
    return rss, th


lock = threading.Lock()
SENT = [0]


def count(n=1):
    with lock:
        SENT[0] += n


def get(path, timeout=2.0, src="127.0.0.1"):
    """A normal request with http.client: (status, body)."""
    c = http.client.HTTPConnection("127.0.0.1", HP, timeout=timeout, source_address=(src, 0))
    try:
        count()
        c.request("GET", path)
        r = c.getresponse()
        return r.status, r.read()
    finally:
        c.close()


def connect(src="127.0.0.1", timeout=2.0):
    s = socket.socket()
    s.settimeout(timeout)
    s.bind((src, 0))
    s.connect(("127.0.0.1", HP))
    return s


def exchange(data, timeout=1.0, src="127.0.0.1"):
    """Send raw bytes, read until the server closes or timeout: the bytes read."""
    count()
    out = b""
    try:
        s = connect(src, timeout)
    except OSError:
        return out
    end = time.monotonic() + timeout
    try:
        s.sendall(data)
    except OSError:
        pass
    try:
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            s.settimeout(left)
            d = s.recv(65536)
            if not d:
                break
            out += d
    except OSError:
        pass
    s.close()
    return out


STATUS_RE = re.compile(rb"HTTP/1\.[01] (\d{3}) [A-Z]")  # a pipelined answer follows a body directly
PASSWD_RE = re.compile(rb"root:[^:\n]*:0:0:")


def statuses(out):
    return [int(m.group(1)) for m in STATUS_RE.finditer(out)]


def state_ok(body):
    """The body is the station's state: JSON, version 1, its one unit."""
    try:
        js = json.loads(body)
        return js["version"] == 1 and len(js["units"]) == 1
    except (ValueError, KeyError, TypeError):
        return False


def body_of(out):
    return out.split(b"\r\n\r\n", 1)[1] if b"\r\n\r\n" in out else b""


def table_body(b):
    """One of the fixed table's answers: a file, a tile, the state or the config."""
    if b in KNOWN or b.startswith(b"\x89PNG tile "):
        return True
    try:
        js = json.loads(b)
        return js.get("version") == 1 or "tiles" in js
    except ValueError:
        return False


# ---- what the storm sends ---------------------------------------------------------
HOST = b"Host: 127.0.0.1:%d" % HP  # the station answers 421 to a Host not its own
H = HOST + b"\r\nConnection: close\r\n"


def req(path, method=b"GET", version=b"HTTP/1.1", headers=b"", body=b""):
    if isinstance(path, str):
        path = path.encode()
    return method + b" " + path + b" " + version + b"\r\n" + H + headers + b"\r\n" + body


def form(body, extra=b"", ctype=b"application/x-www-form-urlencoded", header=b"X-Ripwatch: 1\r\n",
         path="/api/ack"):
    return req(path, b"POST", headers=header + b"Content-Type: " + ctype + b"\r\n" +
               b"Content-Length: %d\r\n" % len(body) + extra, body=body)


def chunked(body, sizes):
    out, i = b"", 0
    for n in sizes:
        out += b"%x\r\n" % n + body[i:i + n] + b"\r\n"
        i += n
    return out + b"0\r\n\r\n"


def multipart(fields, boundary=b"stormXYZ"):
    out = b""
    for k, v in fields:
        out += b"--" + boundary + b"\r\nContent-Disposition: form-data; name=\"" + k + b"\"\r\n\r\n" + v + b"\r\n"
    return out + b"--" + boundary + b"--\r\n"


TRAVERSAL = ["/../../../../etc/passwd", "/%2e%2e/%2e%2e/%2e%2e/etc/passwd", "/%2E%2E%2F%2E%2E%2Fetc%2Fpasswd",
             "//etc/passwd", "/leaflet/../../etc/passwd", "/leaflet/..%2f..%2f..%2fetc%2fpasswd",
             "/leaflet/%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd", "/..%252f..%252fetc%252fpasswd",
             "/leaflet/images/../../../../../../etc/passwd", "/etc/passwd", "/tiles/../../etc/passwd",
             "/index.html%00.php", "/api/state%00/../../etc/passwd", "/%00/etc/passwd", "/leaflet/leaflet.js%00",
             "/..\\..\\..\\etc\\passwd", "/leaflet/..%5c..%5cetc%5cpasswd", "/%c0%ae%c0%ae/%c0%ae%c0%ae/etc/passwd",
             "/proc/self/environ", "/leaflet/../../../../proc/self/cmdline", "/.git/config", "/web/index.html",
             "/leaflet/", "/leaflet", "/leaflet/images/", "/./index.html", "/index.html/", "/app.js/.",
             "/app.js?../../etc/passwd", "/leaflet/leaflet.js#../../etc/passwd"]
RAW_NUL = [b"/etc/passwd\x00.png", b"/leaflet/leaflet.js\x00/../../../etc/passwd", b"/\x00../../etc/passwd",
           b"/api/state\x00x"]
TILE_BAD = ["/tiles/-1/0/0", "/tiles/0/-1/0", "/tiles/0/0/-1", "/tiles/23/0/0", "/tiles/22/4194304/0",
            "/tiles/1/2/0", "/tiles/1/0/2", "/tiles/99999999999999999999/0/0", "/tiles/0/99999999999999999999/0",
            "/tiles/9223372036854775808/0/0", "/tiles/0/0/18446744073709551616", "/tiles/00000000/0/0",
            "/tiles/0/0/0/0", "/tiles/0/0/0/../../../etc/passwd", "/tiles/a/b/c", "/tiles/0/0/0.exe",
            "/tiles/0/0", "/tiles/", "/tiles", "/tiles/0x1/0/0", "/tiles/+1/0/0", "/tiles/%201/0/0",
            "/tiles/1/1/1.png.png", "/tiles/0/0/0.png?x=1;DROP TABLE tiles", "/tiles/1e3/0/0",
            "/tiles/0/0/0'", "/tiles/0/0/0%00.png", "/tiles//0/0", "/tiles/0//0", "/tiles/1.5/0/0"]
GRID_BAD = ["/api/grid", "/api/grid?unit=", "/api/grid?unit", "/api/grid?=x", "/api/grid?unit=" + "u" * 20000,
            "/api/grid?unit=nosuch", "/api/grid?unit=ripwatch", "/api/grid?unit=ripwatch&unit=x",
            "/api/grid?unit=%ff%fe%00", "/api/grid?%%%", "/api/grid?unit=%", "/api/grid?" + "&" * 5000,
            "/api/grid?" + "a=b&" * 3000, "/api/grid?unit=../../etc/passwd", "/api/grid/ripwatch"]
OK_BODY = b"key=R1&by=storm"  # a well-formed acknowledge of a rip that does not exist: 404


def cases():
    """(name, request bytes, extra codes allowed, traversal?) for one storm request."""
    r = random.random
    c = [
        ("random bytes", os.urandom(random.randint(1, 4096)), (), False),
        ("random text", bytes(random.randint(32, 126) for _ in range(random.randint(1, 300))) + b"\r\n\r\n", (), False),
        ("truncated line", random.choice([b"G", b"GET", b"GET ", b"GET /", b"GET /api/state", b"GET /api/state HTTP/1",
                                          b"GET /api/state HTTP/1.1", b"GET /api/state HTTP/1.1\r\nHost: a",
                                          b"\r\n", b"\r\n\r\n\r\n", b"GET /api/state HTTP/1.1\r\n\r"]), (), False),
        ("bad method", req("/", random.choice([b"FOO", b"DELETE", b"PUT", b"PATCH", b"OPTIONS", b"TRACE",
                                               b"CONNECT", b"get", b"G\x01T", b"GETGETGET" * 200, b"PRI",
                                               b"POST\x00GET"])), (), False),
        ("bad version", req("/api/state", version=random.choice([b"HTTP/0.9", b"HTTP/9.9", b"HTTP/2.0", b"HTTP/1.1x",
                                                                 b"HTTP/01.1", b"http/1.1", b"HTTP/1", b"HTTP/",
                                                                 b"HTTP/1.1 HTTP/1.1", b"FTP/1.0"])), (505,), False),
        ("HTTP/0.9 request", b"GET /api/state\r\n", (), False),
        ("huge header", req("/", headers=b"X-Big: " + b"a" * random.randint(66000, 300000) + b"\r\n"), (), False),
        ("thousands of headers", req("/api/state", headers=b"".join(b"X-%d: v\r\n" % i for i in range(random.randint(9000, 20000)))), (), False),
        ("many headers (under the limit)", req("/api/state", headers=b"".join(b"X-%d: v\r\n" % i for i in range(500))), (200,), False),
        ("long url", req("/" + "a" * random.randint(70000, 200000)), (), False),
        ("long url (under the limit)", req("/nothing/" + "b" * 8000), (), False),
        ("header without colon", req("/api/state", headers=b"NoColonHere\r\n"), (), False),
        ("header folding", req("/api/state", headers=b"X-A: a\r\n  folded\r\n"), (200,), False),
        ("bare LF", b"GET /api/state HTTP/1.1\n" + HOST + b"\nConnection: close\n\n", (200,), False),
        ("bad Host", b"GET /api/state HTTP/1.1\r\nConnection: close\r\n" + random.choice(
            [b"Host: evil.example:%d" % HP, b"Host: 127.0.0.1:1", b"Host: 127.0.0.1", b"Host: [::1", b"Host: [",
             b"Host: []:%d" % HP, b"Host: " + b"h" * 300, b"Host: 127.0.0.1:99999999999999999999", b"Host: :",
             b"Host: ", b"Host: 127.0.0.1:%d" % HP + b"\r\nHost: evil", b"Host: 127.0.0.1:+%d" % HP,
             b"Host: 127.0.0.1:%d " % HP + b"x", b"Host: localhost.:%d" % HP]) + b"\r\n\r\n", (), False),
        ("traversal", req(random.choice(TRAVERSAL)), (), True),
        ("traversal (raw NUL)", req(random.choice(RAW_NUL)), (), True),
        ("bad tile", req(random.choice(TILE_BAD)), (), True),
        ("bad grid", req(random.choice(GRID_BAD)), (), False),
        ("ack without header", form(OK_BODY, header=b""), (), False),
        ("ack with X-Ripwatch: 0", form(OK_BODY, header=b"X-Ripwatch: 0\r\n"), (), False),
        ("ack without body", req("/api/ack", b"POST", headers=b"X-Ripwatch: 1\r\n"), (), False),
        ("ack bad fields", form(random.choice([b"", b"key=R1", b"by=x", b"key=1&by=x", b"key=R&by=x", b"key=R-1&by=x",
                                               b"key=R12345678901&by=x", b"key=R1&by=", b"key=R1&by=%01",
                                               b"key=R1&by=" + b"a" * 100, b"key=R1&by=%20%20", b"key=R1%00&by=x",
                                               b"key=" + b"R" * 500 + b"&by=x", b"&&&&", b"=&=&=", b"key&by",
                                               b"key=R1&by=x\x00y", b"%%%%=%%%%", b"key=R1&by=%ZZ"])), (), False),
        ("ack of no rip", form(OK_BODY), (), False),
        ("ack body over 1 KiB", form(b"key=R1&by=x&pad=" + b"p" * random.randint(1100, 200000)), (), False),
        ("ack chunked", form(b"").replace(b"Content-Length: 0\r\n", b"Transfer-Encoding: chunked\r\n") +
         chunked(OK_BODY, [3, 5, 7]), (), False),
        ("ack chunked over 1 KiB", form(b"").replace(b"Content-Length: 0\r\n", b"Transfer-Encoding: chunked\r\n") +
         chunked(b"key=R1&by=" + b"z" * 3000, [1000, 1000, 1010]), (), False),
        ("ack bad chunks", form(b"").replace(b"Content-Length: 0\r\n", b"Transfer-Encoding: chunked\r\n") +
         random.choice([b"zz\r\nkey\r\n0\r\n\r\n", b"ffffffffffffffffffff\r\nkey=R1\r\n", b"-5\r\nkey=R1\r\n0\r\n\r\n",
                        b"3\r\nkey=R1&by=x\r\n0\r\n\r\n"]), (), False),
        ("ack Content-Length longer than the body", form(OK_BODY).replace(b"Content-Length: 15", b"Content-Length: 400"), (), False),
        ("ack Content-Length shorter than the body", form(OK_BODY).replace(b"Content-Length: 15", b"Content-Length: 5"), (), False),
        ("ack bad Content-Length", form(OK_BODY).replace(b"Content-Length: 15", random.choice(
            [b"Content-Length: -1", b"Content-Length: 99999999999999999999999", b"Content-Length: abc",
             b"Content-Length: 15\r\nContent-Length: 3"])), (), False),
        ("ack multipart", form(multipart([(b"key", b"R1"), (b"by", b"storm")]), ctype=b"multipart/form-data; boundary=stormXYZ"), (), False),
        ("ack multipart bad", form(random.choice([multipart([(b"key", b"R1" * 600)]), b"--stormXYZ\r\n\r\n\r\n",
                                                  multipart([(b"by", b"x" * 2000)])]),
                                   ctype=random.choice([b"multipart/form-data; boundary=stormXYZ", b"multipart/form-data",
                                                        b"multipart/form-data; boundary="])), (), False),
        ("ack other type", form(OK_BODY, ctype=random.choice([b"text/plain", b"application/json", b""])), (), False),
        ("settings without header", form(b"unit=ripwatch&token=" + TOKEN + b"&threshold=0.5", header=b"",
                                         path="/api/settings"), (), False),
        ("settings bad", form(random.choice([b"", b"unit=ripwatch", b"unit=ripwatch&token=wrong&threshold=0.5",
                                             b"unit=ripwatch&token=" + TOKEN[:-1] + b"&threshold=0.5",
                                             b"unit=ripwatch&token=" + TOKEN + b"x&threshold=0.5",
                                             b"unit=ripwatch&token=" + b"t" * 500 + b"&threshold=0.5",
                                             b"unit=ripwatch&token=%00&threshold=0.5", b"token=&unit=",
                                             b"unit=nosuch&token=" + TOKEN + b"&threshold=0.5",
                                             b"unit=" + b"u" * 100 + b"&token=" + TOKEN,
                                             b"unit=ripwatch&token=" + TOKEN + b"&threshold=" + b"9" * 400,
                                             b"unit=ripwatch&token=" + TOKEN + b"&threshold=nan",
                                             b"unit=ripwatch&token=" + TOKEN + b"&threshold=-1",
                                             b"unit=ripwatch&token=" + TOKEN + b"&threshold=1e308",
                                             b"unit=ripwatch&token=" + TOKEN + b"&window=0x10",
                                             b"unit=ripwatch&token=" + TOKEN + b"&threshold=0.5" + b"&x=y" * 300]),
                              path="/api/settings"), (), False),
        ("post elsewhere", req(random.choice(["/", "/api/state", "/tiles/0/0/0", "/api/events"]), b"POST",
                               headers=b"X-Ripwatch: 1\r\nContent-Length: 3\r\n", body=b"a=b"), (), False),
        ("get with a body", req("/nothing", headers=b"Content-Length: 2000\r\n", body=b"x" * 2000), (), False),
    ]
    return c[int(r() * len(c))]


# ---- the storm's threads ---------------------------------------------------------------
stop = threading.Event()
bad = []  # (name, request head, what was wrong)
answers = {}  # status (or "closed") -> count
seen = {}  # name -> count
alive_fail = []
peak = [0, 0]  # RSS, threads
piped = [0, 0]  # pipelines sent, fully answered


def note(name, data, why):
    with lock:
        if len(bad) < 20:
            bad.append((name, data[:80], why))


def worker(src):
    while not stop.is_set():
        name, data, allow, trav = cases()
        with lock:
            seen[name] = seen.get(name, 0) + 1
        out = exchange(data, timeout=0.5, src=src)
        with lock:
            for st in statuses(out) or ["closed"]:
                answers[st] = answers.get(st, 0) + 1
        if PASSWD_RE.search(out):
            note(name, data, "the content of /etc/passwd")
        for st in statuses(out):
            if not (400 <= st < 500 or st == 503 or st in allow or (trav and st == 200)):
                note(name, data, "status %d" % st)
        if trav and 200 in statuses(out) and not table_body(body_of(out)):
            note(name, data, "a 200 whose body is not one of the fixed table's files")


def pipeliner():
    while not stop.is_set():
        n = random.randint(2, 12)
        one = b"GET /api/state HTTP/1.1\r\n" + HOST + b"\r\n\r\n"
        data = one * n + b"GET /tiles/0/0/0.png HTTP/1.1\r\n" + H + b"\r\n"
        out = exchange(data, timeout=2.0)
        sts = statuses(out)
        with lock:
            piped[0] += 1
            piped[1] += sts == [200] * (n + 1) and out.endswith(b"\x89PNG tile 0/0/0")
        # a pipeline with junk in it: the good ones answered, then a 4xx or the end
        out = exchange(one + b"BLAH\x01\x02 / HTTP/1.1\r\n\r\n" + one.replace(b"\r\n\r\n", b"\r\nConnection: close\r\n\r\n"), timeout=1.0)
        sts = statuses(out)
        if sts[:1] not in ([], [200]) or any(not (400 <= s < 500 or s in (200, 503)) for s in sts):
            note("pipeline with junk", b"", "statuses %s" % sts)


def slowloris(src):
    socks = []
    for _ in range(8):
        try:
            s = connect(src)
            count()
            s.sendall(b"GET /api/state HTTP/1.1\r\n" + HOST + b"\r\n")
            socks.append(s)
        except OSError:
            pass
    while not stop.wait(1.0):
        for s in socks:
            try:
                s.send(b"X")
            except OSError:
                pass
    for s in socks:
        s.close()


def sse_churn(src):
    n = 0
    while not stop.is_set():
        try:
            s = connect(src, 2.0)
            count()
            s.sendall(b"GET /api/events HTTP/1.1\r\n" + HOST + b"\r\n\r\n")
            k = n % 3
            if k == 0:  # reads the first event, then drops
                got = b""
                while b"event: state" not in got:
                    d = s.recv(4096)
                    if not d:
                        break
                    got += d
                if b"event: state" not in got and not stop.is_set():
                    note("event stream", b"", "no first event")
            elif k == 1:  # never reads
                time.sleep(0.3)
            else:  # resets the connection
                s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00\x00\x00\x00\x00")
            s.close()
        except OSError:
            pass
        n += 1


def mid_response():
    while not stop.is_set():
        try:
            s = connect("127.0.0.1", 2.0)
            count()
            s.sendall(b"GET /leaflet/leaflet.js HTTP/1.1\r\n" + HOST + b"\r\n\r\nGET /api/state HTTP/1.1\r\n" + HOST + b"\r\n\r\n")
            s.recv(random.choice([1, 100, 5000]))
            if random.random() < 0.5:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00\x00\x00\x00\x00")
            s.close()
        except OSError:
            pass
        time.sleep(0.02)


def monitor():
    while not stop.is_set():
        if base.poll() is not None:
            alive_fail.append(time.monotonic())
            return
        try:
            rss, th = status()
            peak[0], peak[1] = max(peak[0], rss), max(peak[1], th)
        except OSError:
            pass
        time.sleep(0.1)


try:
    t_start = time.monotonic()
    up = None
    for _ in range(50):
        try:
            up = get("/api/state", 0.5)
            break
        except OSError:
            time.sleep(0.1)
    check("the server answers /api/state", up is not None and up[0] == 200,
          "%s" % (up[0] if up else "no answer"))

    # ---- warm-up: the page's requests, several at a time, as browsers do --------
    WARM = ["/", "/app.js", "/style.css", "/leaflet/leaflet.js", "/leaflet/leaflet.css", "/api/state", "/api/config",
            "/tiles/0/0/0.png", "/tiles/1/0/0.png", "/leaflet/images/marker-icon.png"]
    warm_bad = []

    def warm(i):
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            p = WARM[random.randrange(len(WARM))]
            try:
                st, body = get(p)
                if st != 200 or (p == "/api/state" and not state_ok(body)):
                    warm_bad.append((p, st))
            except (OSError, ValueError) as e:
                warm_bad.append((p, repr(e)))

    ws = [threading.Thread(target=warm, args=(i,)) for i in range(10)]
    [w.start() for w in ws]
    sse_warm = [connect("127.0.0.1") for _ in range(3)]
    for s in sse_warm:
        s.sendall(b"GET /api/events HTTP/1.1\r\n" + HOST + b"\r\n\r\n")
    [w.join() for w in ws]
    for s in sse_warm:
        s.close()
    check("warm-up: every normal request answered 200", not warm_bad, "%d sent, %s" % (SENT[0], warm_bad[:3]))
    st, body = get("/tiles/1/0/0.png")
    check("a tile is the MBTiles row counted from the south", st == 200 and body == b"\x89PNG tile 1/0/1", repr(body[:20]))
    st, body = get("/api/state")
    check("/api/state is the state (JSON with its unit, link down)",
          st == 200 and state_ok(body) and json.loads(body)["units"][0]["link"] in ("down", "connecting"),
          "%d bytes" % len(body))

    # ---- exact answers to a few bad requests, one of each ------------------------------
    EXACT = [
        ("unknown path", req("/nothing"), 404),
        ("a foreign Host", b"GET /api/state HTTP/1.1\r\nHost: evil.example:%d\r\nConnection: close\r\n\r\n" % HP, 421),
        ("a second Host", b"GET /api/state HTTP/1.1\r\n" + HOST + b"\r\nHost: evil.example\r\nConnection: close\r\n\r\n", 400),
        ("bad method", req("/", b"DELETE"), 405),
        ("POST elsewhere", req("/api/state", b"POST", headers=b"Content-Length: 0\r\n"), 405),
        ("HTTP/9.9", req("/api/state", version=b"HTTP/9.9"), 505),
        ("HTTP/0.9", req("/api/state", version=b"HTTP/0.9"), 505),
        ("no version", b"GET /api/state\r\n\r\n", 400),
        ("huge header", req("/", headers=b"X-Big: " + b"a" * 70000 + b"\r\n"), 431),
        ("long url", req("/" + "a" * 70000), 414),
        ("encoded traversal", req("/%2e%2e/%2e%2e/etc/passwd"), 404),
        ("traversal from /leaflet", req("/leaflet/../../etc/passwd"), 404),
        ("%00 in the path", req("/index.html%00.php"), 404),
        ("%00 after /api/state", req("/api/state%00x"), 404),
        ("negative tile", req("/tiles/0/-1/0"), 404),
        ("tile past its zoom", req("/tiles/1/2/0"), 404),
        ("overflowing tile", req("/tiles/0/0/18446744073709551616"), 404),
        ("tile with an extra part", req("/tiles/0/0/0/0"), 404),
        ("grid without unit", req("/api/grid"), 404),
        ("grid of an unknown unit", req("/api/grid?unit=" + "u" * 5000), 404),
        ("ack without X-Ripwatch", form(OK_BODY, header=b""), 403),
        ("ack without a type", req("/api/ack", b"POST", headers=b"X-Ripwatch: 1\r\nContent-Length: 0\r\n"), 415),
        ("ack without by", form(b"key=R1"), 400),
        ("ack with a bad key", form(b"key=R1x&by=a"), 400),
        ("ack with a NUL in the key", form(b"key=R1%00x&by=a"), 400),
        ("ack with a long name", form(b"key=R1&by=" + b"a" * 64), 400),
        ("ack of no rip", form(OK_BODY), 404),
        ("ack over 1 KiB", form(OK_BODY + b"&pad=" + b"p" * 1100), 413),
        ("ack chunked", form(b"").replace(b"Content-Length: 0\r\n", b"Transfer-Encoding: chunked\r\n") +
         chunked(OK_BODY, [3, 5, 7]), 404),
        ("ack multipart", form(multipart([(b"key", b"R1"), (b"by", b"storm")]),
                               ctype=b"multipart/form-data; boundary=stormXYZ"), 404),
        ("settings without X-Ripwatch", form(b"unit=ripwatch&token=" + TOKEN + b"&threshold=0.5", header=b"",
                                             path="/api/settings"), 403),
        ("settings with a wrong token", form(b"unit=ripwatch&token=" + TOKEN[:-1] + b"&threshold=0.5",
                                             path="/api/settings"), 403),
        ("settings with a token too long", form(b"unit=ripwatch&token=" + TOKEN + b"t" * 200 + b"&threshold=0.5",
                                                path="/api/settings"), 403),
        ("settings of no unit", form(b"unit=nosuch&token=" + TOKEN + b"&threshold=0.5", path="/api/settings"), 400),
        ("settings of a unit whose link is down", form(b"unit=ripwatch&token=" + TOKEN + b"&threshold=0.5",
                                                       path="/api/settings"), 503),
        ("settings multipart, a part without a name", form(b"--stormXYZ\r\n\r\n\r\n", path="/api/settings",
                                                           ctype=b"multipart/form-data; boundary=stormXYZ"), 403),
        ("ack multipart, a part without a name", form(b"--stormXYZ\r\n\r\n\r\n",
                                                      ctype=b"multipart/form-data; boundary=stormXYZ"), 400),
    ]
    wrong = []
    for name, data, want in EXACT:
        sts = statuses(exchange(data, timeout=2.0))
        if sts[:1] != [want]:
            wrong.append("%s: %s, not %d" % (name, sts or "closed", want))
    check("exact answers to %d bad requests (404, 405, 421, 505, 400, 431, 414, 403, 415, 413, 503)" % len(EXACT),
          not wrong and base.poll() is None, "; ".join(wrong))

    time.sleep(1.2)
    rss0, th0 = status()
    print("  warm-up: %d requests; VmRSS %d kB, %d threads" % (SENT[0], rss0, th0))
    sent_warm = SENT[0]

    # ---- the storm ------------------------------------------------------------------------
    threads = [threading.Thread(target=worker, args=("127.0.0.%d" % (1 + i % 2),)) for i in range(10)]
    threads += [threading.Thread(target=pipeliner), threading.Thread(target=mid_response),
                threading.Thread(target=slowloris, args=("127.0.0.3",)),
                threading.Thread(target=sse_churn, args=("127.0.0.4",)),
                threading.Thread(target=sse_churn, args=("127.0.0.4",)), threading.Thread(target=monitor)]
    [t.start() for t in threads]
    time.sleep(STORM_S)
    stop.set()
    [t.join() for t in threads]
    storm_n = SENT[0] - sent_warm
    print("  storm: %d requests in %.0f s; %d kinds; peak VmRSS %d kB, peak %d threads"
          % (storm_n, STORM_S, len(seen), peak[0], peak[1]))
    print("  the storm's answers: " + ", ".join("%s %d" % (k, v) for k, v in sorted(answers.items(), key=str)))
    check("the server lived through the storm", not alive_fail and base.poll() is None,
          "exit status %s" % base.poll())
    check("every kind of bad request was sent", len(seen) >= 30, "%d kinds" % len(seen))
    check("every answer to a bad request was a 4xx (505 for a version, 503 when full or the unit is down) or the connection closed;"
          " no /etc/passwd, no file outside the fixed table", not bad, "; ".join("%s %r: %s" % b for b in bad[:5]))
    check("pipelined requests all answered, in order", piped[1] >= 1 and piped[1] >= piped[0] * 0.8,
          "%d of %d pipelines" % (piped[1], piped[0]))

    # ---- afterwards ---------------------------------------------------------------------------
    t0 = time.monotonic()
    try:
        st, body = get("/api/state", 1.0)
        ok = st == 200 and state_ok(body)
    except OSError as e:
        ok, st = False, repr(e)
    dt = time.monotonic() - t0
    check("after the storm /api/state answers 200 with valid JSON within 1 s", ok and dt < 1.0,
          "%s in %.3f s" % (st, dt))

    # the per-address limit: 40 held connections from one address, at most 32 kept;
    # another address is still served meanwhile
    held = []
    for _ in range(40):
        try:
            s = connect("127.0.0.5", 1.0)
            s.sendall(b"GET /api/state HTTP/1.1\r\n" + HOST + b"\r\n")
            held.append(s)
        except OSError:
            pass
    time.sleep(0.5)
    kept = 0
    for s in held:
        try:
            s.setblocking(False)
            d = s.recv(1)
            kept += d != b""
        except BlockingIOError:
            kept += 1
        except OSError:
            pass
    try:
        st, _ = get("/api/state", 1.0)
    except OSError as e:
        st = repr(e)
    check("one address gets at most 32 connections, another is still served", kept <= 32 and kept >= 20 and st == 200,
          "%d of 40 kept, the other address got %s" % (kept, st))
    for s in held:
        s.close()

    t0 = time.monotonic()
    rss1, th1 = status()
    while time.monotonic() - t0 < 5 and th1 > th0 + 1:
        time.sleep(0.2)
        rss1, th1 = status()
    time.sleep(0.5)
    rss1, th1 = status()
    print("  after: VmRSS %d kB (warm-up %d kB, %+d kB), %d threads (warm-up %d) %.1f s after the storm"
          % (rss1, rss0, rss1 - rss0, th1, th0, time.monotonic() - t0 + 0.5))
    check("threads back near the warm-up's within a few seconds", 0 < th1 <= th0 + 1, "%d, warm-up %d" % (th1, th0))
    try:
        with open("/proc/%d/maps" % PID) as f:
            asan = "libasan" in f.read()
    except OSError:
        asan = False
    if asan:  # its quarantine keeps freed memory (up to 256 MB); LeakSanitizer checks at exit
        print("  resident memory not compared: AddressSanitizer's quarantine holds freed memory")
    else:
        check("resident memory within %d MB of the warm-up's" % (RSS_SLACK_KB // 1024), rss1 > 0 and rss1 - rss0 <= RSS_SLACK_KB,
              "%+d kB" % (rss1 - rss0))

    # ---- SIGTERM with event streams open (some read, some never) -------------------------------
    streams = [connect("127.0.0.1") for _ in range(6)]
    for s in streams:
        s.sendall(b"GET /api/events HTTP/1.1\r\n" + HOST + b"\r\n\r\n")
    for s in streams[:3]:
        s.recv(4096)
    time.sleep(0.3)
    t0 = time.monotonic()
    base.send_signal(signal.SIGTERM)
    try:
        rc = base.wait(5)
    except subprocess.TimeoutExpired:
        rc = None
    dt = time.monotonic() - t0
    check("SIGTERM with 6 event streams open: stopped within 3 s, status 0", rc == 0 and dt < 3.0,
          "status %s after %.2f s" % (rc, dt))
    for s in streams:
        s.close()
    print("  %d requests in all, %.1f s" % (SENT[0], time.monotonic() - t_start))
except OSError as e:  # the server went away under the checks
    check("the checks ran to their end", False, repr(e))
finally:
    if base.poll() is None:
        base.kill()
        base.wait()
    err.close()

with open(T + "/base.err", errors="replace") as f:
    log = f.read()
san = [l for l in log.splitlines() if "Sanitizer" in l or "runtime error:" in l]
check("no sanitizer report", not san, "; ".join(san[:3]))
finish()
