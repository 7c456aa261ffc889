"""Set-up comes first (issue 9): no makefile may ask the machine about installed packages while make reads it.

On a fresh machine make reads every makefile before `deps` has run mk/install-deps.sh; a `$(shell pkg-config ...)`
evaluated then stays empty for the whole run (make demo once linked the SIL without ODE). The test reads the
makefiles with query commands on PATH that log every call, with an up-to-date deps stamp in a scratch build
folder so nothing is installed: a query made while reading shows in the log. Then the deps rule itself must be
what writes ODE's flags, from a pkg-config that answers only after "install"."""
import os
import subprocess
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
QUERIES = ("pkg-config", "dpkg", "dpkg-query", "which", "apt-cache")


def _shims(tmp_path, log, pkg_config_answer=None):
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    for q in QUERIES:
        body = f'echo "{q} $*" >> "{log}"\n'
        if q == "pkg-config" and pkg_config_answer is not None:
            body += f'case "$*" in *--cflags*) echo "{pkg_config_answer[0]}";; *) echo "{pkg_config_answer[1]}";; esac\n'
        else:
            body += "exit 1\n"
        (bin_ / q).write_text("#!/bin/sh\n" + body)
        (bin_ / q).chmod(0o755)
    return bin_


def _make(bin_, build, *args):
    env = dict(os.environ, PATH=f"{bin_}:{os.environ['PATH']}")
    return subprocess.run(["make", "--no-print-directory", "-n", f"BUILD={build}", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=120)


def test_no_makefile_queries_the_machine_while_it_is_read(tmp_path):
    log = tmp_path / "queries.log"
    build = tmp_path / "build"
    build.mkdir()
    # an up-to-date deps stamp: make has nothing to install and nothing to remake before it reads the rest
    (build / "deps.mk").write_text("ODE_CFLAGS := -DPROBE\nODE_LIBS := -lode -lm\n")
    os.utime(build / "deps.mk", None)
    bin_ = _shims(tmp_path, log)
    for goal in ("demo", "test", "host", "bench"):
        r = _make(bin_, build, goal)
        queried = log.read_text() if log.exists() else ""
        assert queried == "", f"make -n {goal} asked the machine while reading the makefiles:\n{queried}"
        assert r.returncode == 0, r.stderr
        # and the flags the build uses are the ones the deps rule wrote
        if goal == "host":
            assert "-DPROBE" in r.stdout and "-lode" in r.stdout


def test_the_deps_rule_writes_odes_flags_after_installing(tmp_path):
    """Remaking the deps stamp runs mk/install-deps.sh, then asks pkg-config: in that order, and the answer lands
    in the included makefile. A fake install step stands in for apt-get (the real one runs on a fresh machine in
    `make demo`); the rule itself is the real one."""
    log = tmp_path / "queries.log"
    build = tmp_path / "build"
    build.mkdir()
    bin_ = _shims(tmp_path, log, pkg_config_answer=("-DFROM_PKGCONFIG", "-lode"))
    fake = tmp_path / "install-deps.sh"
    fake.write_text(textwrap.dedent(f"""\
        #!/bin/sh
        echo "install-deps" >> "{log}"
    """))
    fake.chmod(0o755)
    env = dict(os.environ, PATH=f"{bin_}:{os.environ['PATH']}")
    r = subprocess.run(["make", "--no-print-directory", f"BUILD={build}", f"INSTALL_DEPS={fake}", "deps"],
                       cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    calls = log.read_text().splitlines()
    assert calls[0] == "install-deps", calls
    assert calls[1:] and all(c.startswith("pkg-config") for c in calls[1:]), calls
    deps_mk = (build / "deps.mk").read_text()
    assert "ODE_CFLAGS := -DFROM_PKGCONFIG" in deps_mk and "ODE_LIBS := -lode -lm" in deps_mk
