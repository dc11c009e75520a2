"""The base station's page in headless Chromium (Selenium), against a real
ripwatch replay serving Modbus TCP and a real ripwatch-base --http.
Called by base_web.sh: BUILD TMP TRUTH_LAT TRUTH_LON SCREENSHOT. Prints one
"ok:" or "FAIL:" line a check and "N passed, M failed" (tests/e2e/lib.sh's
shape); exits 1 on any failure."""
import json, math, os, signal, socket, sqlite3, subprocess, sys, time
import http.client, urllib.error, urllib.parse, urllib.request

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By

from checks import check, finish, free_port  # tests/e2e/checks.py

B, T, TLAT, TLON, SHOT = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]


def dist_m(lat1, lon1, lat2, lon2):
    dn = (lat2 - lat1) * 111320.0
    de = (lon2 - lon1) * 111320.0 * math.cos(math.radians(lat1))
    return math.hypot(dn, de)


def wait(what, fn, seconds):
    end = time.time() + seconds
    while time.time() < end:
        try:
            v = fn()
            if v:
                return v
        except Exception:
            pass
        time.sleep(0.2)
    return None


MB, HP = free_port(), free_port()
procs = []


def replay(tag):
    p = subprocess.Popen([B + "/ripwatch", "replay", T + "/c/video.y4m", "--config", T + "/c/pose.ini",
                          "--no-srt", "--quiet", "--out", T + "/out" + tag, "--modbus", "tcp:127.0.0.1:%d" % MB,
                          "--hold", "60"], stdout=subprocess.DEVNULL, stderr=open(T + "/rw" + tag + ".log", "w"))
    procs.append(p)
    return p


rw = replay("1")
TOKEN = "lifeguard-tower-3-token"
with open(T + "/token", "w") as f:
    f.write(TOKEN + "\n")
base = subprocess.Popen([B + "/ripwatch-base", "--port", "tcp:127.0.0.1:%d" % MB, "--unit", "tower3",
                         "--out", T + "/base", "--http", "127.0.0.1:%d" % HP, "--interval", "0.25",
                         "--settings-token-file", T + "/token"],
                        stdout=open(T + "/base.log", "w"), stderr=open(T + "/base.err", "w"))
procs.append(base)
URL = "http://127.0.0.1:%d/" % HP

opts = webdriver.ChromeOptions()
opts.binary_location = "/usr/bin/chromium"
for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
          "--autoplay-policy=no-user-gesture-required", "--window-size=1280,860", "--hide-scrollbars"):
    opts.add_argument(a)
drv = None
try:
    drv = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    drv.set_page_load_timeout(20)
    ok = wait("page", lambda: drv.get(URL) or True, 10)
    check("the page loads from ripwatch-base --http", ok and "ripwatch" in drv.title, drv.title)
    js = drv.execute_script
    check("Leaflet is served locally and the map is up",
          wait("leaflet", lambda: js("return !!(window.L && document.querySelector('.leaflet-container'))"), 10))
    check("the page gets pushed updates (Server-Sent Events)",
          wait("sse", lambda: js("return window.ripwatch.sse === 'open' && window.ripwatch.updates > 1"), 15))

    # the alert: on the map within a few seconds of the station's NEW line
    def new_line():
        return [l for l in open(T + "/base.log") if " NEW " in l]
    got = wait("alert", new_line, 60)
    t_alert = time.time()
    check("the station prints the rip's NEW line", got, got[0].strip()[:60] if got else "")
    markers = wait("marker", lambda: js("var m = window.ripwatch.markers; return Object.keys(m).length ? m : null"), 10)
    lag = time.time() - t_alert
    check("one rip marker on the map within 3 s of the alert", markers and len(markers) == 1 and lag <= 3,
          "%.1f s, %s" % (lag, list(markers) if markers else None))
    if markers:
        key, m = list(markers.items())[0]
        time.sleep(1)
        m = js("return window.ripwatch.markers")[key]
        jl = [json.loads(l) for l in open(T + "/base/alerts.jsonl")]
        d_alert = min(dist_m(m["lat"], m["lon"], e["lat_deg"], e["lon_deg"])
                      for e in jl if e["event"] in ("NEW", "CHANGED"))
        d_truth = dist_m(m["lat"], m["lon"], TLAT, TLON)
        check("the marker is at the alert's position (alerts.jsonl, 1 m)", d_alert <= 1.0, "%.2f m" % d_alert)
        check("the marker is within 15 m of the clip's true rip", d_truth <= 15.0, "%.1f m" % d_truth)
        label = wait("label", lambda: js("return Array.from(document.querySelectorAll('.rip-label')).map(function (t) { return t.textContent; }).join(' | ')"), 5)
        check("the rip's label gives its key and speed in m/s", label and key in label and "m/s" in label, label)
    drone = js("return window.ripwatch.drones['tower3'] || null")
    st = js("return window.ripwatch.state")
    u = st["units"][0]
    check("the drone is on the map at the unit's position", drone and u["drone"] and
          dist_m(drone["lat"], drone["lon"], u["drone"]["lat"], u["drone"]["lon"]) < 0.5, str(drone))
    check("the footprint and the grid are placed on the map", u["footprint"] and
          wait("grid", lambda: js("return window.ripwatch.gridCells"), 10), "cells %s" % js("return window.ripwatch.gridCells"))
    check("the panel shows the unit, its link and frames",
          "tower3" in drv.find_element(By.ID, "unit-list").text and "OK" in drv.find_element(By.ID, "unit-list").text)

    # the alarm: visible and audible
    check("the alarm banner shows", drv.find_element(By.ID, "alarm").is_displayed())
    check("the alarm tone plays (Web Audio)", wait("tone", lambda: js("return window.ripwatch.alarm.tones >= 1"), 5),
          "tones %s" % js("return window.ripwatch.alarm.tones"))
    time.sleep(0.5)
    drv.save_screenshot(SHOT)
    check("screenshot saved", os.path.getsize(SHOT) > 10000, SHOT)

    # acknowledge with one click
    box = drv.find_element(By.ID, "ack-by")
    box.clear()
    box.send_keys("J. Rivera")
    drv.find_element(By.ID, "ack").click()
    acked = wait("ack", lambda: js("return !window.ripwatch.alarm.active && window.ripwatch.state.rips.length && "
                                   "window.ripwatch.state.rips[0].acknowledged"), 5)
    check("acknowledge clears the alarm", acked and not drv.find_element(By.ID, "alarm").is_displayed(), str(acked))
    tones = js("return window.ripwatch.alarm.tones")
    time.sleep(3)
    check("no more tones once acknowledged", js("return window.ripwatch.alarm.tones") == tones)
    rows = sqlite3.connect(T + "/base/history.gpkg").execute(
        "SELECT unit, acknowledged_by, rip FROM rip_events WHERE event = 'acknowledged'").fetchall()
    check("the history has who acknowledged it", rows and rows[0][0] == "tower3" and rows[0][1] == "J. Rivera",
          str(rows))

    # the API itself, and a foreign Host (DNS rebinding) refused
    with urllib.request.urlopen("http://127.0.0.1:%d/api/state" % HP, timeout=5) as r:
        st2 = json.loads(r.read().decode())
    check("GET /api/state answers the state as JSON", st2["version"] == 1 and st2["units"][0]["name"] == "tower3"
          and st2["rips"][0]["key"] == key, "%d rips" % len(st2["rips"]))
    conn = http.client.HTTPConnection("127.0.0.1", HP, timeout=5)
    conn.request("POST", "/api/ack", body="key=%s&by=evil" % key,
                 headers={"Host": "rebound.example:%d" % HP, "X-Ripwatch": "1",
                          "Content-Type": "application/x-www-form-urlencoded"})
    resp = conn.getresponse()
    check("a request naming another Host is refused (421)", resp.status == 421, "%d" % resp.status)
    conn.close()

    # the settings, behind the token
    def post(path, fields, header=True):
        body = urllib.parse.urlencode(fields).encode()
        req = urllib.request.Request("http://127.0.0.1:%d%s" % (HP, path), data=body, method="POST")
        if header:
            req.add_header("X-Ripwatch", "1")
        try:
            with urllib.request.urlopen(req, timeout=10) as r:
                return r.status, r.read().decode()
        except urllib.error.HTTPError as e:
            return e.code, e.read().decode()
    check("settings: the page shows them with the unit's values",
          wait("settings", lambda: drv.find_element(By.ID, "settings").is_displayed() and
               drv.find_element(By.NAME, "persist_s").get_attribute("value") != "", 10),
          "persistence %s s" % drv.find_element(By.NAME, "persist_s").get_attribute("value"))
    code, txt = post("/api/settings", {"unit": "tower3", "token": TOKEN, "persist_s": "2.5"}, header=False)
    check("settings: a POST without X-Ripwatch is refused (403)", code == 403, "%d" % code)
    code, txt = post("/api/settings", {"unit": "tower3", "token": "x" * 23, "persist_s": "2.5"})
    check("settings: a wrong token is refused (403)", code == 403, "%d %s" % (code, txt.strip()))
    code, txt = post("/api/settings", {"unit": "tower3", "token": TOKEN, "threshold": "2"})
    check("settings: a value ripwatch refuses is said (400)", code == 400 and "refused by ripwatch" in txt,
          "%d %s" % (code, txt.strip()))
    box = drv.find_element(By.NAME, "persist_s")
    box.clear()
    box.send_keys("2.5")
    drv.find_element(By.NAME, "token").send_keys(TOKEN)
    drv.find_element(By.ID, "set-apply").click()
    res = wait("applied", lambda: js("return window.ripwatch.settingsResult"), 10)
    got = wait("read back", lambda: js("var s = window.ripwatch.state.units[0].settings; return s && s.persist_s === 2.5"), 10)
    check("settings: Apply on the page writes ripwatch's persistence (read back 2.5 s)", res == "applied" and got,
          str(res))
    code, txt = post("/api/ack", {"key": "R999", "by": "x"})
    check("acknowledging an unknown rip: 404", code == 404, "%d" % code)

    # a reload keeps the state
    drv.refresh()
    back = wait("reload", lambda: js("return window.ripwatch.updates >= 1 && Object.keys(window.ripwatch.markers).length"), 10)
    check("after a reload the rip is still on the map", back == 1)
    check("after a reload it is still acknowledged and the alarm silent",
          js("return !window.ripwatch.alarm.active && window.ripwatch.state.rips[0].acknowledged.by") == "J. Rivera")
    check("after a reload the name is remembered", drv.find_element(By.ID, "ack-by").get_attribute("value") == "J. Rivera")

    # a phone: narrow, touch-sized controls, nothing off the side
    drv.set_window_size(390, 844)
    time.sleep(0.5)
    phone = js("var m = document.getElementById('map').getBoundingClientRect(), "
               "a = document.getElementById('sound').getBoundingClientRect(); "
               "return {map_w: m.width, map_h: m.height, ack_h: a.height, "
               "scroll_w: document.documentElement.scrollWidth, side_top: "
               "document.getElementById('side').getBoundingClientRect().top, map_bottom: m.bottom}")
    check("on a phone (390 px): the map fills the width, the panel below it, no sideways scroll",
          phone["map_w"] <= 390 and phone["map_w"] >= 370 and phone["side_top"] >= phone["map_bottom"] - 1
          and phone["scroll_w"] <= 391, str(phone))
    check("on a phone: the buttons are touch-sized (44 px or more)", phone["ack_h"] >= 44, str(phone["ack_h"]))
    drv.set_window_size(1280, 860)

    # link down when ripwatch is killed, cleared when it is back
    rw.send_signal(signal.SIGKILL)
    rw.wait()
    t0 = time.time()
    down = wait("down", lambda: js("var u = window.ripwatch.state.units[0]; return u.link === 'down' && "
                                   "!document.getElementById('stale').hidden"), 10)
    check("killing ripwatch shows the link down and the stale banner", down, "%.1f s" % (time.time() - t0))
    check("the banner names the unit", "tower3" in drv.find_element(By.ID, "stale").text, drv.find_element(By.ID, "stale").text)
    rw = replay("2")
    t0 = time.time()
    up = wait("up", lambda: js("var u = window.ripwatch.state.units[0]; return u.link === 'ok' && !u.stale && "
                               "document.getElementById('stale').hidden"), 20)
    check("ripwatch back: link ok and the banner gone", up, "%.1f s" % (time.time() - t0))
    check("the restart cleared the old rip visibly and audibly (notice, cleared list, low tone)",
          wait("cleared", lambda: js("return window.ripwatch.lists && window.ripwatch.lists.cleared.length >= 1 && "
                                     "!document.getElementById('notice').hidden && window.ripwatch.alarm.clearTones >= 1"), 10))
    check("the grid is drawn on one canvas (no canvas left behind per update)",
          js("return document.querySelectorAll('.leaflet-grid-pane canvas').length") == 1,
          "%s canvases after %s updates" % (js("return document.querySelectorAll('.leaflet-grid-pane canvas').length"),
                                            js("return window.ripwatch.updates")))
finally:
    if drv:
        drv.quit()
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
finish()
