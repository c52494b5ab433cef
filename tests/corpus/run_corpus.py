#!/usr/bin/python3
"""Runs the hostile-input corpus that make_corpus.py wrote: one PASS/FAIL line per case and a
summary; exits 1 when any case fails.

Usage: run_corpus.py WORK BRAINMATCH [NAME_REGEX]

Every case runs with a virtual-memory bound (RLIMIT_AS, BRAINMATCH_CORPUS_VMEM_MB, default
4096; 0: none, which an ASan build needs) and a timeout (BRAINMATCH_CORPUS_TIMEOUT seconds,
default 60), with TMPDIR set to an empty folder of its own. A refusal must exit with the
expected code, print exactly one stderr line, `brainmatch: error: ` followed by the case's
pattern, leave no -o folder, no temporary of it and nothing in TMPDIR, and come within the
case's `quick` seconds when it has one. An accepted case must exit 0 and leave its `expect`
paths. A kill case must die by its signal and leave no -o folder (SIGINT/SIGTERM: and no
temporary; SIGKILL: its follow-up run removes the dead run's temporary).
"""
import glob
import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time

WORK, BM = os.path.abspath(sys.argv[1]), sys.argv[2]
ONLY = re.compile(sys.argv[3]) if len(sys.argv) > 3 else None
VMEM_MB = int(os.environ.get("BRAINMATCH_CORPUS_VMEM_MB", "4096"))
TIMEOUT = float(os.environ.get("BRAINMATCH_CORPUS_TIMEOUT", "60"))
SLOW = float(os.environ.get("BRAINMATCH_CORPUS_SLOWDOWN", "1"))  # e.g. 5 under ASan: scales `quick`

with open(os.path.join(WORK, "cases.json")) as f:
    cases = json.load(f)


def limits():
    if VMEM_MB > 0:
        resource.setrlimit(resource.RLIMIT_AS, (VMEM_MB << 20, VMEM_MB << 20))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    os.setsid()


def temporaries(out):
    if not out:
        return []
    out = out.rstrip("/")
    return glob.glob(os.path.join(os.path.dirname(out) or ".", "." + glob.escape(os.path.basename(out)) + ".tmp-*"))


def start(argv, tmp):
    env = dict(os.environ, TMPDIR=tmp)
    return subprocess.Popen([BM, *argv], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, env=env, preexec_fn=limits)


def finish(p, timeout):
    try:
        _, err = p.communicate(timeout=timeout)
        return p.returncode, err.decode(errors="replace"), False
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        _, err = p.communicate()
        return p.returncode, err.decode(errors="replace"), True


def check(c, rc, err, hung, seconds, tmp):
    out = c.get("out")
    if hung:
        return "hung: no answer within %.0f s" % TIMEOUT
    if rc != c["rc"]:
        return "exit code %s, expected %s" % (rc, c["rc"])
    lines = [l for l in err.splitlines() if l.strip()]
    if c["rc"] > 0:
        if c.get("progress_ok"):  # refused after some work: its stage lines, then the one error line
            lines = [l for l in lines if not l.startswith("[brainmatch] ")] if lines else lines
        if len(lines) != 1:
            return "stderr has %d lines, not 1" % len(lines)
        if c.get("progress_ok") and not err.rstrip().splitlines()[-1].startswith("brainmatch: error: "):
            return "the error is not the last stderr line"
        if not lines[0].startswith("brainmatch: error: "):
            return "stderr does not start with 'brainmatch: error: '"
        if not re.search(c["pattern"], lines[0][len("brainmatch: error: "):]):
            return "stderr does not match /%s/" % c["pattern"]
        if out and os.path.lexists(out) and not c.get("keep_out"):
            return "the output folder %s was created" % out
        if c.get("quick") and seconds > c["quick"] * SLOW:
            return "refused only after %.1f s (at most %.0f s expected)" % (seconds, c["quick"] * SLOW)
    if c["rc"] < 0 and out and os.path.lexists(out):
        return "the killed run left its output folder %s" % out
    if c["rc"] != -signal.SIGKILL:
        left = temporaries(out)
        if left:
            return "temporaries left: %s" % ", ".join(os.path.basename(t) for t in left)
    if os.listdir(tmp):
        return "files left in TMPDIR: %s" % ", ".join(sorted(os.listdir(tmp))[:5])
    for e in c.get("expect", []):
        if not os.path.exists(e):
            return "%s is missing" % e
    for e in c.get("absent", []):
        if os.path.lexists(e):
            return "%s is still there" % e
    return ""


def run_case(c):
    tmp = os.path.join(WORK, "tmp", c["name"])
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    t0 = time.monotonic()
    p = start(c["argv"], tmp)
    if c.get("signal"):
        # `after` is a fraction of the same command's duration, timed on unkilled runs: the
        # fastest one seen. Two runs of one command can differ by a third (the sanitizer
        # build beside other tests: 12.5 s, then done before the signal at 8.8 s), so a run
        # that ends before its signal, successfully, counts as one more timing and the case
        # is tried again; it fails when the third still does, or on any other exit.
        rc, err, hung = finish(p, TIMEOUT)
        fastest = time.monotonic() - t0
        if hung or rc != 0:
            return "the unkilled run to time it exited %s" % rc, err, fastest
        for attempt in range(3):
            shutil.rmtree(c["out"], ignore_errors=True)
            shutil.rmtree(tmp, ignore_errors=True)
            os.makedirs(tmp)
            after = c["after"] * fastest
            t0 = time.monotonic()
            p = start(c["argv"], tmp)
            try:
                p.wait(timeout=after)
            except subprocess.TimeoutExpired:
                os.kill(p.pid, c["signal"])
                break
            rc, err, _ = finish(p, 1)
            took = time.monotonic() - t0
            if rc != 0 or attempt == 2:
                return ("the run ended (exit %s) before the signal at %.2f s (%.0f %% of its fastest %.2f s "
                        "unkilled; attempt %d of 3)" % (rc, after, 100 * c["after"], fastest, attempt + 1)), err, took
            fastest = min(fastest, took)
    rc, err, hung = finish(p, TIMEOUT)
    seconds = time.monotonic() - t0
    problem = check(c, rc, err, hung, seconds, tmp)
    then = c.get("then")
    if not problem and then:
        p = start([str(a) for a in then["argv"]], tmp)
        rc, err2, hung = finish(p, TIMEOUT)
        err += err2
        if hung or rc != then["rc"]:
            problem = "the follow-up run exited %s, expected %s" % (rc, then["rc"])
        elif temporaries(c.get("out")):
            problem = "the follow-up run did not remove the dead run's temporary"
    return problem, err, seconds


def main():
    if shutil.which(BM) is None and not os.access(BM, os.X_OK):
        sys.exit("run_corpus: %s is not executable" % BM)
    counts, failed, skipped, weak = {}, [], [], []
    t_all = time.monotonic()
    for c in cases:
        if ONLY and not ONLY.search(c["name"]):
            continue
        kind = c["kind"]
        counts.setdefault(kind, [0, 0])
        if c.get("skip"):
            skipped.append(c["name"])
            print("SKIP  %-36s %s" % (c["name"], c["skip"]))
            continue
        counts[kind][0] += 1
        problem, err, seconds = run_case(c)
        if problem and c.get("known_weak"):
            weak.append(c["name"])
            counts[kind][0] -= 1
            print("WEAK  %-36s %5.1f s  %s (known: %s)" % (c["name"], seconds, problem, c["known_weak"]))
        elif problem:
            failed.append(c["name"])
            print("FAIL  %-36s %5.1f s  %s" % (c["name"], seconds, problem))
            for line in err.splitlines()[-6:]:
                print("        stderr: " + line[:300])
        else:
            counts[kind][1] += 1
            line = err.strip().splitlines()[-1][:150] if err.strip() else ""
            print("PASS  %-36s %5.1f s  %s" % (c["name"], seconds, line))
        sys.stdout.flush()
    total = sum(v[0] for v in counts.values())
    passed = sum(v[1] for v in counts.values())
    by_kind = ", ".join("%s %d/%d" % (k, v[1], v[0]) for k, v in counts.items())
    print("corpus: %d of %d cases passed, %d skipped, %d known weak, in %.0f s (%s); memory bound %s" %
          (passed, total, len(skipped), len(weak), time.monotonic() - t_all, by_kind,
           "%d MiB virtual" % VMEM_MB if VMEM_MB > 0 else "none"))
    if failed:
        print("failed: " + " ".join(failed))
        sys.exit(1)


main()
