#!/usr/bin/env bash
# security.sh - the security claims of docs/deploy.md, checked:
#   1. ripwatch never runs a shell or another program: no system, popen,
#      exec*, fork or posix_spawn in our sources (src, include, platform) nor
#      among the program's imported symbols, and under strace a replay and a
#      live run make exactly one execve (their own start) and no process.
#      The core is built seeing include/ only (the Makefile's own command for
#      src/: a platform header there does not compile), so no OS adapter can
#      creep into it.
#   2. It writes only inside its output directory: every file opened for
#      writing, created, renamed, removed or made (strace -f, every thread)
#      is under --out; the only other calls are mkdir of --out's existing
#      parents, which fail with EEXIST.
#   3. It runs without root: as user nobody (setpriv) it replays a clip into a
#      directory nobody owns, and a directory nobody may not write is one
#      clear line and status 2, before the first frame.
# Modbus writes outside the documented ranges are refused: tests/e2e/modbus.sh
# (part 3, mbprobe --bad-traffic), and the register map in tests/test_regmap.c.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
chmod 755 "$T"
trap 'rm -rf "$T"' EXIT
echo "security checks in $T"
RW="$PWD/$B/ripwatch"

# ---- 1. no other program -------------------------------------------------
PAT='\b(system|popen|execl|execlp|execle|execv|execvp|execvpe|execve|fexecve|fork|vfork|posix_spawnp?)[[:space:]]*\('
hits=$(grep -rnE "$PAT" src include platform | grep -vE '^\S+:[0-9]+:\s*(/?\*|//)' || true)
check "no system/popen/exec/fork/posix_spawn call in src, include, platform" [ -z "$hits" ]
[ -n "$hits" ] && echo "$hits" | sed 's/^/    /'
# the pattern does find such a call (so the check above can fail)
check "... and the search finds one when there is one" \
    bash -c "printf 'int f(void) { return system(\"ls\"); }\n' | grep -qE '$PAT'"
syms=$(nm -D --undefined-only "$RW" | awk '{print $NF}' | sed 's/@.*//' |
    grep -xE 'system|popen|execl|execlp|execle|execv|execvp|execvpe|execve|fexecve|fork|vfork|posix_spawnp?|_Fork' || true)
check "build/ripwatch imports none of them (nm -D)" [ -z "$syms" ]
[ -n "$syms" ] && echo "    imported: $syms"

# ---- 1b. the core sees include/ only --------------------------------------
# The Makefile's own command for a core object, on a probe that includes a
# platform header: it must not compile; with a core header it must.
cc_core=$(make -s -n -B B="$T/lay" "$T/lay/obj/src/rw_error.o" 2>/dev/null | grep -E -- '-c src/rw_error.c' | head -1)
case " $cc_core " in
*" -Iinclude "*) case " $cc_core " in *" -Iplatform "*) flags=bad ;; *) flags=ok ;; esac ;;
*) flags=bad ;;
esac
check "the Makefile compiles src/ with -Iinclude and no -Iplatform" [ "$flags" = ok ]
mkdir -p "$T/lay"
printf '#include "rw_log.h"\nint rw_probe;\n' >"$T/lay/plat.c"
printf '#include "rw_error.h"\nint rw_probe;\n' >"$T/lay/core.c"
# the same command on a probe file (no dependency files)
probe() { eval "$(printf '%s' "$cc_core" | sed "s# -c src/rw_error.c -o [^ ]*# -c $1 -o $T/lay/probe.o#; s# -MMD -MP##")"; }
probe "$T/lay/plat.c" 2>/dev/null
plat=$?
probe "$T/lay/core.c"
core=$?
check "a platform header in the core fails to compile" [ "$plat" -ne 0 ]
check "... and a core header compiles (so the check above can pass)" [ "$core" -eq 0 ]

# ---- 2. writes only inside --out (strace) --------------------------------
"$B/ripwatch-synth" --scene one-rip --seed 3 --frames 30 --out "$T/c" >/dev/null
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
TR='trace=execve,execveat,fork,vfork,clone,clone3,open,openat,openat2,creat,rename,renameat,renameat2,unlink,unlinkat,mkdir,mkdirat,rmdir,link,linkat,symlink,symlinkat,truncate,chmod,fchmodat,chown,fchownat'
strace -f -qq -e "$TR" -o "$T/replay.trace" "$RW" replay "$T/c/video.y4m" --config "$T/c/pose.ini" \
    --out "$T/out" --modbus "tcp:127.0.0.1:$PORT" --hold 0 --quiet 2>"$T/replay.log"
st1=$?
strace -f -qq -e "$TR" -o "$T/run.trace" "$RW" run --source - --config "$T/c/pose.ini" --out "$T/live" \
    --set live.snapshot_s=0.2 < "$T/c/video.y4m" 2>"$T/run.log"
st2=$?
check "strace: replay and run succeed under strace" bash -c "[ $st1 -eq 0 ] && [ $st2 -eq 0 ]"
cat > "$T/audit.py" <<'PY'
import os, re, sys
trace, out = sys.argv[1], os.path.realpath(sys.argv[2])
call = re.compile(r'^(\d+)\s+(\w+)\((.*)\)\s+=\s+(-?\d+|\?)(?:\s+(\w+))?')
execs, procs, bad, writes = 0, 0, [], 0
WRITE = ('O_WRONLY', 'O_RDWR', 'O_CREAT', 'O_TRUNC', 'O_APPEND')
def inside(p):
    p = os.path.realpath(p)
    return p == out or p.startswith(out + '/')
def parents(p):
    p = os.path.realpath(p)
    return out.startswith(p.rstrip('/') + '/') or p == '/'
for line in open(trace):
    m = call.match(line)
    if not m:
        continue
    pid, name, args, ret, err = m.groups()
    paths = re.findall(r'"((?:[^"\\]|\\.)*)"', args)
    ok = ret not in ('?',) and not ret.startswith('-')
    if name in ('execve', 'execveat'):
        execs += 1
        continue
    if name in ('fork', 'vfork') or (name in ('clone', 'clone3') and 'CLONE_THREAD' not in args):
        procs += 1
        continue
    if name in ('open', 'openat', 'openat2'):
        if not any(f in args for f in WRITE):
            continue
        targets = paths[:1]
    elif name in ('clone', 'clone3'):
        continue
    else:
        targets = paths
    for p in targets:
        if inside(p):
            writes += ok
        elif name in ('mkdir', 'mkdirat') and not ok and err == 'EEXIST' and parents(p):
            pass  # rw_mkdir_p walking down to --out
        else:
            bad.append(line.strip())
print('    %s: %d write calls inside %s, %d execve, %d new processes, %d outside'
      % (os.path.basename(trace), writes, out, execs, procs, len(bad)))
for b in bad[:10]:
    print('    OUTSIDE: ' + b)
sys.exit(0 if writes > 0 and execs == 1 and procs == 0 and not bad else 1)
PY
check "replay (pose, Modbus TCP): writes only inside --out, one execve, no process" \
    python3 "$T/audit.py" "$T/replay.trace" "$T/out"
check "run (stdin, snapshots): writes only inside --out, one execve, no process" \
    python3 "$T/audit.py" "$T/run.trace" "$T/live"
# the audit sees a write outside (so the checks above can fail)
printf '1 openat(AT_FDCWD, "/etc/x", O_WRONLY|O_CREAT, 0644) = 3\n1 execve("/bin/ripwatch", [], []) = 0\n' > "$T/fake.trace"
check "... and the audit refuses a trace with a write elsewhere" bash -c "! python3 '$T/audit.py' '$T/fake.trace' '$T/out' >/dev/null"

# ---- 3. no root -----------------------------------------------------------
if [ "$(id -u)" = 0 ] && command -v setpriv >/dev/null; then
    mkdir -p "$T/nobody" "$T/rootonly"
    chown nobody "$T/nobody"
    chmod 755 "$T/rootonly"
    chmod -R a+rX "$T/c" "$PWD/$B" 2>/dev/null
    AS_NOBODY="setpriv --reuid=nobody --regid=nogroup --clear-groups"
    $AS_NOBODY "$RW" replay "$T/c/video.y4m" --config "$T/c/pose.ini" --out "$T/nobody/out" --quiet 2>"$T/nobody.log"
    check "as user nobody: a replay with a pose works (status 0, outputs written)" \
        bash -c "[ $? -eq 0 ] && [ -s '$T/nobody/out/rips.json' ] && [ \$(stat -c %U '$T/nobody/out/rips.json') = nobody ]"
    $AS_NOBODY "$RW" replay "$T/c/video.y4m" --out "$T/rootonly/out" --quiet 2>"$T/denied.log"
    check "as user nobody, an output directory it may not write: status 2, one line naming it" \
        bash -c "[ $? -eq 2 ] && [ \$(wc -l < '$T/denied.log') -eq 1 ] && grep -qE '^ripwatch: .*/rootonly/out: cannot create output directory: Permission denied$' '$T/denied.log'"
else
    echo "  (not root: the run-as-nobody checks need root to switch user; ripwatch already runs unprivileged here)"
    "$RW" replay "$T/c/video.y4m" --out "$T/plain" --quiet 2>/dev/null
    check "as an ordinary user: a replay works" [ $? -eq 0 ]
fi
finish
