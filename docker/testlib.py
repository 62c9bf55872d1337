#!/usr/bin/env python3
"""Helpers of docker/test.sh (python3 + PyYAML, Debian's python3-yaml; nothing else).

  testlib.py compose FILE PROJECT SERVICE OUTDIR
      Reads docker/compose.yml the way compose v2 would for the parts it uses (variables
      ${VAR}, ${VAR:-default}, ${VAR-default}, $VAR, $$ from the environment; relative paths
      against the file's folder) and writes OUTDIR/compose.env (shell assignments: image,
      build context, ports, volume, secret, grace) and OUTDIR/run.sh, the `docker run` of the
      service. So the test runs the container exactly as the compose file describes it where
      compose v2 is absent, and a key the translation does not know fails the test (naming
      it) instead of being dropped silently.
  testlib.py cluster FILE PROJECT OUTDIR
      The same for a file of several services (docker/compose.cluster.yml; also anchors,
      merge keys, x- extension fields, depends_on, several secrets, no or one port): the
      project's network PROJECT_default, on which each service is reachable by its name,
      OUTDIR/run-SERVICE.sh for each and OUTDIR/cluster.env (CL_SERVICES in start order,
      CL_<SERVICE>_IMAGE/CONTAINER/HOST_PORT/ENV_<VAR>/WAIT_HEALTHY..., CL_VOLUMES).
  testlib.py snapshot BASE_URL TOKEN OUT.json
      Every job (GET /v1/jobs, all pages) and, for each succeeded job, its signal list and a
      SHA-256 of the first and last signal's samples (CSV): what a later container must still serve.
  testlib.py compare BEFORE.json AFTER.json
      Every job of BEFORE is in AFTER; a job final in BEFORE is unchanged in AFTER (object
      and results); one not final then is final now. Exit 1 naming each difference.
  testlib.py submit BASE_URL TOKEN BODY      prints the new job's id
  testlib.py state BASE_URL TOKEN ID         prints the job's state
  testlib.py idle BASE_URL TOKEN SECONDS     waits until no job is queued or running
  testlib.py post BASE_URL TOKEN PATH BODY   POSTs BODY, prints the new object's id
  testlib.py nodes BASE_URL TOKEN            /v1/nodes: id host alive|dead busy jobs_done workers
  testlib.py study-wait BASE_URL TOKEN ID SECONDS
                                             waits until the study is final (or SECONDS pass);
                                             prints state total succeeded failed cancelled
"""
import hashlib
import json
import os
import re
import shlex
import sys
import urllib.error
import urllib.parse
import urllib.request

FINAL = ("succeeded", "failed", "cancelled")


def die(msg):
    print("testlib.py: " + msg, file=sys.stderr)
    sys.exit(1)


# ---- compose.yml -> docker run ----------------------------------------------------------

VAR = re.compile(r"\$(?:(\$)|\{([A-Za-z_][A-Za-z0-9_]*)(?:(:?-)([^}]*))?\}|([A-Za-z_][A-Za-z0-9_]*))")


def interpolate(value, where):
    if isinstance(value, dict):
        return {k: interpolate(v, where + "." + str(k)) for k, v in value.items()}
    if isinstance(value, list):
        return [interpolate(v, "%s[%d]" % (where, i)) for i, v in enumerate(value)]
    if not isinstance(value, str):
        return value

    def one(m):
        if m.group(1):
            return "$"
        name = m.group(2) or m.group(5)
        val = os.environ.get(name)
        if m.group(3) == ":-" and not val:
            return m.group(4)
        if m.group(3) == "-" and val is None:
            return m.group(4)
        return val or ""

    return VAR.sub(one, value)


def duration_s(text, where):
    m = re.fullmatch(r"(?:(\d+)m)?(?:(\d+)s)?", str(text))
    if not m or not (m.group(1) or m.group(2)):
        die("%s: duration '%s' not understood (use e.g. 40s or 1m30s)" % (where, text))
    return int(m.group(1) or 0) * 60 + int(m.group(2) or 0)


def check_keys(d, allowed, where):
    for k in d:
        if k not in allowed:
            die("%s.%s: not handled by docker/test.sh's plain-docker path "
                "(docker/testlib.py compose); add it there" % (where, k))


def load(path):
    """The compose file as a dict, YAML anchors and merge keys (<<) resolved, variables
    substituted; and its folder (relative paths are against it)."""
    import yaml  # python3-yaml

    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        die("%s: %s" % (path, e))
    if not isinstance(doc, dict):
        die("%s: not a mapping" % path)
    return interpolate(doc, path), os.path.dirname(os.path.abspath(path))


def environment(s):
    env = s.get("environment") or {}
    if isinstance(env, list):
        env = dict(e.split("=", 1) if "=" in e else (e, os.environ.get(e, "")) for e in env)
    return {k: "" if v is None else str(v) for k, v in env.items()}


def compose(path, project, service, outdir):
    doc, here = load(path)
    check_keys(doc, ("name", "services", "volumes", "secrets"), path)
    svcs = doc.get("services") or {}
    if service not in svcs:
        die("%s: no service '%s'" % (path, service))
    s = svcs[service]
    w = "%s: services.%s" % (path, service)
    check_keys(s, ("build", "image", "init", "restart", "ports", "environment", "secrets",
                   "volumes", "stop_signal", "stop_grace_period"), w)
    out = {"C_SERVICE": service, "C_PROJECT": project}
    if "image" not in s:
        die(w + ".image: missing (the test builds and runs that tag)")
    out["C_IMAGE"] = s["image"]
    b = s.get("build") or {}
    check_keys(b, ("context", "dockerfile"), w + ".build")
    out["C_CONTEXT"] = os.path.normpath(os.path.join(here, b.get("context", ".")))
    out["C_DOCKERFILE"] = os.path.join(out["C_CONTEXT"], b.get("dockerfile", "Dockerfile"))
    args = ["--label", "com.docker.compose.project=" + project,
            "--label", "com.docker.compose.service=" + service]
    if s.get("init"):
        args.append("--init")
    if s.get("restart"):
        args += ["--restart", s["restart"]]
    ports = s.get("ports") or []
    if len(ports) != 1:
        die(w + ".ports: the test expects exactly one published port")
    m = re.fullmatch(r"(\d+\.\d+\.\d+\.\d+):(\d+):(\d+)(/tcp)?", str(ports[0]))
    if not m:
        die(w + ".ports[0]: '%s' is not HOST_IP:HOST_PORT:PORT" % ports[0])
    out["C_HOST_IP"], out["C_HOST_PORT"], out["C_PORT"] = m.group(1), m.group(2), m.group(3)
    args += ["-p", "%s:%s:%s" % m.group(1, 2, 3)]
    for k, v in environment(s).items():
        args += ["-e", "%s=%s" % (k, v)]
        out["C_ENV_" + k] = v
    vols = s.get("volumes") or []
    if len(vols) != 1 or not isinstance(vols[0], str) or vols[0].count(":") != 1:
        die(w + ".volumes: the test expects one named volume NAME:PATH")
    vname, vtarget = vols[0].split(":")
    if vname not in (doc.get("volumes") or {}):
        die(w + ".volumes: '%s' is not a top-level named volume" % vname)
    out["C_VOLUME_KEY"], out["C_VOLUME"] = vname, "%s_%s" % (project, vname)
    out["C_VOLUME_TARGET"] = vtarget
    secs = s.get("secrets") or []
    if len(secs) != 1 or not isinstance(secs[0], str):
        die(w + ".secrets: the test expects one secret (short form)")
    sname = secs[0]
    top = (doc.get("secrets") or {}).get(sname)
    if not top or "file" not in top:
        die("%s: secrets.%s: missing or not a file secret" % (path, sname))
    out["C_SECRET"] = sname
    out["C_SECRET_FILE"] = os.path.normpath(os.path.join(here, top["file"]))
    out["C_SECRET_TARGET"] = "/run/secrets/" + sname
    if s.get("stop_signal"):
        args += ["--stop-signal", s["stop_signal"]]
    grace = duration_s(s.get("stop_grace_period", "10s"), w + ".stop_grace_period")
    out["C_STOP_GRACE"] = str(grace)
    args += ["--stop-timeout", str(grace)]

    q = shlex.quote
    with open(os.path.join(outdir, "compose.env"), "w") as f:
        f.write("# from %s (docker/testlib.py compose)\n" % path)
        for k, v in out.items():
            f.write("%s=%s\n" % (k, q(str(v))))
    with open(os.path.join(outdir, "run.sh"), "w") as f:
        f.write("""#!/bin/sh
# `docker run -d` of service %(svc)s as %(file)s describes it (docker/testlib.py compose).
#   run.sh NAME [more docker run options]   (they come last, so --restart no wins)
# DT_VOLUME replaces the volume's source, DT_SECRET_FILE the secret's ("" = no secret);
# DT_VOLUME_MODE=ro mounts the volume read-only.
set -eu
name=$1; shift
vol=${DT_VOLUME-%(vol)s}
sec=${DT_SECRET_FILE-%(sec)s}
if [ -n "$sec" ]; then
  set -- --mount "type=bind,src=$sec,dst=%(sectarget)s,readonly" "$@"
fi
exec docker run -d --name "$name" %(args)s -v "$vol:%(vtarget)s${DT_VOLUME_MODE:+:$DT_VOLUME_MODE}" "$@" %(image)s
""" % {"svc": service, "file": path, "vol": q(out["C_VOLUME"]),
       "sec": q(out["C_SECRET_FILE"]), "sectarget": out["C_SECRET_TARGET"],
       "args": " ".join(q(a) for a in args), "vtarget": q(vtarget), "image": q(out["C_IMAGE"])})
    os.chmod(os.path.join(outdir, "run.sh"), 0o755)


def cluster(path, project, outdir):
    """Every service of a compose file of several (docker/compose.cluster.yml) as `docker run`
    on the project's own network, each reachable from the others by its service name, as
    compose v2 would run them: OUTDIR/run-SERVICE.sh for each and OUTDIR/cluster.env."""
    doc, here = load(path)
    check_keys([k for k in doc if not str(k).startswith("x-")],
               ("name", "services", "volumes", "secrets"), path)
    svcs = doc.get("services") or {}
    if not svcs:
        die(path + ": no services")
    top_vols = doc.get("volumes") or {}
    top_secs = doc.get("secrets") or {}
    net = project + "_default"
    out = {"CL_PROJECT": project, "CL_NETWORK": net}
    q = shlex.quote

    def var(name):
        return re.sub(r"[^A-Za-z0-9]", "_", name).upper()

    # Start order: every service after those it depends on.
    order, seen = [], set()

    def visit(name, chain):
        if name in seen:
            return
        if name in chain:
            die("%s: services.%s: depends_on makes a cycle (%s)" % (path, name, " -> ".join(chain + [name])))
        if name not in svcs:
            die("%s: services.%s: depends on an unknown service" % (path, chain[-1]))
        deps = svcs[name].get("depends_on") or []
        for d in (deps if isinstance(deps, list) else list(deps)):
            visit(d, chain + [name])
        seen.add(name)
        order.append(name)

    for name in svcs:
        visit(name, [])
    out["CL_SERVICES"] = " ".join(order)
    vols_used = set()
    for name in order:
        s = svcs[name]
        w = "%s: services.%s" % (path, name)
        V = "CL_" + var(name) + "_"
        check_keys(s, ("build", "image", "init", "restart", "ports", "environment", "secrets",
                       "volumes", "stop_signal", "stop_grace_period", "depends_on"), w)
        if "image" not in s:
            die(w + ".image: missing (the test builds and runs that tag)")
        cname = "%s-%s-1" % (project, name)       # compose v2's container name
        out[V + "IMAGE"], out[V + "CONTAINER"] = s["image"], cname
        b = s.get("build")
        if b is not None:
            if isinstance(b, str):
                b = {"context": b}
            check_keys(b, ("context", "dockerfile"), w + ".build")
            out[V + "CONTEXT"] = os.path.normpath(os.path.join(here, b.get("context", ".")))
            out[V + "DOCKERFILE"] = os.path.join(out[V + "CONTEXT"], b.get("dockerfile", "Dockerfile"))
        args = ["--label", "com.docker.compose.project=" + project,
                "--label", "com.docker.compose.service=" + name,
                "--network", net, "--network-alias", name]
        if s.get("init"):
            args.append("--init")
        if s.get("restart"):
            args += ["--restart", s["restart"]]
        ports = s.get("ports") or []
        if len(ports) > 1:
            die(w + ".ports: the test expects at most one published port")
        for i, p in enumerate(ports):
            m = re.fullmatch(r"(\d+\.\d+\.\d+\.\d+):(\d+):(\d+)(/tcp)?", str(p))
            if not m:
                die("%s.ports[%d]: '%s' is not HOST_IP:HOST_PORT:PORT" % (w, i, p))
            out[V + "HOST_IP"], out[V + "HOST_PORT"], out[V + "PORT"] = m.group(1, 2, 3)
            args += ["-p", "%s:%s:%s" % m.group(1, 2, 3)]
        for k, v in environment(s).items():
            args += ["-e", "%s=%s" % (k, v)]
            out[V + "ENV_" + var(k)] = v
        for i, v in enumerate(s.get("volumes") or []):
            if not isinstance(v, str) or v.count(":") != 1:
                die("%s.volumes[%d]: the test expects a named volume NAME:PATH" % (w, i))
            vname, vtarget = v.split(":")
            if vname not in top_vols:
                die("%s.volumes[%d]: '%s' is not a top-level named volume" % (w, i, vname))
            vols_used.add("%s_%s" % (project, vname))
            args += ["-v", "%s_%s:%s" % (project, vname, vtarget)]
            out[V + "VOLUME"], out[V + "VOLUME_TARGET"] = "%s_%s" % (project, vname), vtarget
        for i, sname in enumerate(s.get("secrets") or []):
            if not isinstance(sname, str):
                die("%s.secrets[%d]: the test expects the short form (a name)" % (w, i))
            t = top_secs.get(sname)
            if not t or "file" not in t:
                die("%s: secrets.%s: missing or not a file secret" % (path, sname))
            src = os.path.normpath(os.path.join(here, t["file"]))
            out["CL_SECRET_" + var(sname) + "_FILE"] = src
            args += ["--mount", "type=bind,src=%s,dst=/run/secrets/%s,readonly" % (src, sname)]
        deps = s.get("depends_on") or []
        if isinstance(deps, dict):
            for d, c in deps.items():
                cond = (c or {}).get("condition", "service_started")
                if cond not in ("service_started", "service_healthy"):
                    die("%s.depends_on.%s.condition: '%s' not handled" % (w, d, cond))
            healthy = [d for d, c in deps.items() if (c or {}).get("condition") == "service_healthy"]
        else:
            healthy = []
        out[V + "DEPENDS"] = " ".join(deps if isinstance(deps, list) else list(deps))
        out[V + "WAIT_HEALTHY"] = " ".join(healthy)
        if s.get("stop_signal"):
            args += ["--stop-signal", s["stop_signal"]]
        grace = duration_s(s.get("stop_grace_period", "10s"), w + ".stop_grace_period")
        out[V + "STOP_GRACE"] = str(grace)
        args += ["--stop-timeout", str(grace)]
        with open(os.path.join(outdir, "run-%s.sh" % name), "w") as f:
            f.write("""#!/bin/sh
# `docker run -d` of service %(svc)s as %(file)s describes it (docker/testlib.py cluster),
# on network %(net)s (made first). More docker run options may follow (they come last).
set -eu
exec docker run -d --name %(cname)s %(args)s "$@" %(image)s
""" % {"svc": name, "file": path, "net": net, "cname": q(cname),
                    "args": " ".join(q(a) for a in args), "image": q(s["image"])})
        os.chmod(os.path.join(outdir, "run-%s.sh" % name), 0o755)
    out["CL_VOLUMES"] = " ".join(sorted(vols_used))
    with open(os.path.join(outdir, "cluster.env"), "w") as f:
        f.write("# from %s (docker/testlib.py cluster)\n" % path)
        for k, v in out.items():
            f.write("%s=%s\n" % (k, q(str(v))))


# ---- the API, for snapshots -----------------------------------------------------------

def get(base, token, path, raw=False):
    rq = urllib.request.Request(base + path, headers={"Authorization": "Bearer " + token})
    try:
        with urllib.request.urlopen(rq, timeout=60) as r:
            body = r.read()
    except urllib.error.HTTPError as e:
        die("GET %s: %d %s" % (path, e.code, e.read()[:300]))
    except OSError as e:
        die("GET %s: %s" % (path, e))
    return body if raw else json.loads(body)


def snapshot(base, token, out):
    jobs, page = [], None
    while True:
        q = "/v1/jobs?limit=100" + ("&page_token=" + urllib.parse.quote(page) if page else "")
        r = get(base, token, q)
        jobs += r["jobs"]
        page = r.get("next_page_token")
        if not page:
            break
    snap = {}
    for j in jobs:
        e = {"job": j}
        if j["state"] == "succeeded":
            sig = get(base, token, "/v1/jobs/%s/signals" % j["id"])
            e["signals"] = sig
            names = [x["name"] for x in sig["signals"]]
            # The first and the last signal's samples: ~50 per job would make a snapshot of
            # the suite's jobs take a minute; the list already has every signal's size.
            e["data"] = {n: hashlib.sha256(get(base, token, "/v1/jobs/%s/signals/%s?format=csv"
                                               % (j["id"], urllib.parse.quote(n)), raw=True))
                         .hexdigest() for n in sorted(set(names[:1] + names[-1:]))}
        snap[j["id"]] = e
    with open(out, "w") as f:
        json.dump(snap, f, indent=1, sort_keys=True)
    print("%d jobs (%d succeeded, %d signals hashed)"
          % (len(snap), sum(1 for e in snap.values() if "data" in e),
             sum(len(e.get("data", {})) for e in snap.values())))


def compare(before, after):
    a, b = json.load(open(before)), json.load(open(after))
    bad = []
    for jid, e in a.items():
        if jid not in b:
            bad.append("job %s (%s, %s) is gone" % (jid, e["job"]["state"], e["job"].get("label")))
            continue
        f = b[jid]
        st = e["job"]["state"]
        if st in FINAL:
            for k in ("job", "signals", "data"):
                if e.get(k) != f.get(k):
                    bad.append("job %s: %s differs" % (jid, k))
        elif f["job"]["state"] not in FINAL:
            bad.append("job %s: was %s, now %s, not final" % (jid, st, f["job"]["state"]))
    for m in bad:
        print("FAIL: " + m)
    print("%d earlier jobs checked, %d differences" % (len(a), len(bad)))
    sys.exit(1 if bad else 0)


def submit(base, token, body):
    rq = urllib.request.Request(base + "/v1/jobs", data=body.encode(), method="POST",
                                headers={"Authorization": "Bearer " + token,
                                         "Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(rq, timeout=60) as r:
            print(json.loads(r.read())["id"])
    except (urllib.error.HTTPError, OSError) as e:
        die("POST /v1/jobs: %s" % e)


def post(base, token, path, body):
    """POST a JSON body; prints the new object's id (a job's, a study's)."""
    rq = urllib.request.Request(base + path, data=body.encode(), method="POST",
                                headers={"Authorization": "Bearer " + token,
                                         "Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(rq, timeout=60) as r:
            print(json.loads(r.read())["id"])
    except (urllib.error.HTTPError, OSError) as e:
        die("POST %s: %s" % (path, e))


def nodes(base, token):
    """GET /v1/nodes as lines: id host alive busy jobs_done workers."""
    for n in get(base, token, "/v1/nodes")["nodes"]:
        print(n["id"], n["host"], "alive" if n.get("alive") else "dead", n["busy"],
              n["jobs_done"], n["workers"])


def study_wait(base, token, sid, timeout):
    """Waits until the study is final; prints its state and job counts
    (state total succeeded failed cancelled)."""
    import time
    until = time.monotonic() + float(timeout)
    while True:
        st = get(base, token, "/v1/studies/" + sid)
        if st["state"] in FINAL or time.monotonic() > until:
            j = st["jobs"]
            print(st["state"], j["total"], j["succeeded"], j["failed"], j["cancelled"])
            return
        time.sleep(0.5)


def idle(base, token, timeout):
    import time
    until = time.monotonic() + float(timeout)
    while True:
        busy = [j["id"] for st in ("queued", "running")
                for j in get(base, token, "/v1/jobs?view=brief&limit=100&state=" + st)["jobs"]]
        if not busy:
            return
        if time.monotonic() > until:
            die("still queued or running after %s s: %s" % (timeout, " ".join(busy)))
        time.sleep(0.5)


def main(argv):
    if len(argv) == 6 and argv[1] == "compose":
        compose(*argv[2:])
    elif len(argv) == 5 and argv[1] == "cluster":
        cluster(*argv[2:])
    elif len(argv) == 5 and argv[1] == "snapshot":
        snapshot(*argv[2:])
    elif len(argv) == 4 and argv[1] == "compare":
        compare(*argv[2:])
    elif len(argv) == 5 and argv[1] == "submit":
        submit(*argv[2:])
    elif len(argv) == 6 and argv[1] == "post":
        post(*argv[2:])
    elif len(argv) == 4 and argv[1] == "nodes":
        nodes(*argv[2:])
    elif len(argv) == 6 and argv[1] == "study-wait":
        study_wait(*argv[2:])
    elif len(argv) == 5 and argv[1] == "idle":
        idle(*argv[2:])
    elif len(argv) == 5 and argv[1] == "state":
        print(get(argv[2], argv[3], "/v1/jobs/" + argv[4])["state"])
    else:
        die("usage: see the top of docker/testlib.py")


if __name__ == "__main__":
    main(sys.argv)
