"""checks.py - the Python end-to-end drivers' share of tests/e2e/lib.sh:
check(NAME, COND, DETAIL) prints one "ok:" or "FAIL:" line and counts it,
finish() prints "N passed, M failed" and exits 1 on any failure;
free_port() is a TCP port on 127.0.0.1 nobody listens on now."""
import socket
import sys

COUNT = {"pass": 0, "fail": 0}


def check(name, cond, detail=""):
    key, word = ("pass", "ok") if cond else ("fail", "FAIL")
    COUNT[key] += 1
    print("  %s: %s%s" % (word, name, " (" + detail + ")" if detail else ""))
    sys.stdout.flush()


def finish():
    print("%d passed, %d failed" % (COUNT["pass"], COUNT["fail"]))
    sys.exit(1 if COUNT["fail"] else 0)


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p
