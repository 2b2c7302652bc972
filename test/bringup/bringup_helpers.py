"""Paths and small helpers of the bring-up tests (a uniquely named module)."""
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'config'
DOCS = REPO / 'docs'

for _pkg in ('iajr_bringup', 'iajr_sim', 'iajr_control', 'iajr_hw_bridge'):
    try:
        __import__(_pkg)
    except ImportError:  # plain `pytest test/bringup` from a source checkout
        sys.path.insert(0, str(REPO / 'src' / _pkg))


# ------------------------------------------------------------------ processes (ROS tests)
import os  # noqa: E402
import random  # noqa: E402
import re  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402


# One ROS domain for the whole run (scripts/test sets one; plain pytest gets a random one),
# discovery limited to this host: no cross-talk with other graphs.
os.environ['ROS_DOMAIN_ID'] = (os.environ.get('IAJR_TEST_DOMAIN_ID') or os.environ.get(
    'ROS_DOMAIN_ID') or str(random.randint(101, 200)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


def ros_env(**extra):
    """The environment for child processes: this run's domain, localhost discovery."""
    env = dict(os.environ)
    env['MPLBACKEND'] = 'Agg'
    env['PYTHONUNBUFFERED'] = '1'
    env.update({k: str(v) for k, v in extra.items()})
    return env


class Proc:
    """A process in its own process group; stdout and stderr lines collected by threads."""

    def __init__(self, cmd, env=None, cwd=None, stdin=False, shell=False):
        self.cmd = cmd
        self.popen = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            stdin=subprocess.PIPE if stdin else subprocess.DEVNULL, text=True,
            env=env, cwd=cwd, start_new_session=True, bufsize=1, shell=shell,
            executable='/bin/bash' if shell else None)
        self.out, self.err = [], []
        self._cond = threading.Condition()
        self._threads = [threading.Thread(target=self._read, args=(s, sink), daemon=True)
                         for s, sink in ((self.popen.stdout, self.out),
                                         (self.popen.stderr, self.err))]
        for t in self._threads:
            t.start()

    def _read(self, stream, sink):
        for line in stream:
            with self._cond:
                sink.append(line.rstrip('\n'))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    @property
    def text(self):
        return '\n'.join(self.out + self.err)

    def wait_for(self, pattern, timeout=20.0, count=1, start=0):
        """Wait until ``count`` lines (stdout or stderr, from index ``start`` of stdout)
        match; returns the matching stdout+stderr lines."""
        rx = re.compile(pattern)
        end = time.monotonic() + timeout
        with self._cond:
            while True:
                hits = [ln for ln in self.out[start:] + self.err if rx.search(ln)]
                if len(hits) >= count:
                    return hits
                dead = self.popen.poll() is not None and not any(
                    t.is_alive() for t in self._threads)
                left = end - time.monotonic()
                if left <= 0 or dead:
                    raise AssertionError(
                        f'{pattern!r} not seen within {timeout} s from {self.cmd}'
                        f' (exit {self.popen.poll()}):\nstdout: {self.out[-30:]}\n'
                        f'stderr: {self.err[-30:]}')
                self._cond.wait(min(left, 0.2))

    def send(self, line):
        self.popen.stdin.write(line + '\n')
        self.popen.stdin.flush()

    def wait(self, timeout=30.0):
        try:
            self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f'{self.cmd} did not exit within {timeout} s:\n{self.text}')
        for t in self._threads:
            t.join(5)
        return self.popen.returncode

    def interrupt(self):
        """Ctrl-C, delivered once: SIGINT to the leader (bash execs a simple command, and
        ``ros2 run`` forwards it to its executable). A terminal's Ctrl-C reaches the whole
        group, but ``ros2 run`` then does not forward it (kernel-sent), so the executable sees
        it once either way; ``killpg`` from here would make it twice."""
        try:
            os.kill(self.popen.pid, signal.SIGINT)
        except ProcessLookupError:
            pass

    def kill(self, grace=5.0):
        if self.popen.poll() is None:
            self.interrupt()
            try:
                self.popen.wait(grace)
            except subprocess.TimeoutExpired:
                pass
        try:
            os.killpg(self.popen.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        try:
            self.popen.wait(2)
        except subprocess.TimeoutExpired:
            pass


class Spawner:
    """Starts processes and kills every process group it started (``close``)."""

    def __init__(self, env=None, cwd=None):
        self.env = env or ros_env()
        self.cwd = cwd or str(REPO)
        self.procs = []

    def __call__(self, *cmd, stdin=False, env=None):
        p = Proc(list(cmd), env=env or self.env, cwd=self.cwd, stdin=stdin)
        self.procs.append(p)
        return p

    def shell(self, command, stdin=False, env=None):
        """A command line as the guide gives it, run by bash (variables expanded)."""
        p = Proc(command, env=env or self.env, cwd=self.cwd, stdin=stdin, shell=True)
        self.procs.append(p)
        return p

    def close(self):
        for p in reversed(self.procs):
            p.kill()
        self.procs = []


# ------------------------------------------------------------------ the guide's commands
GUIDE = DOCS / 'bringup.md'
GUIDE_VARIABLES = ('IAJR_ROBOT', 'IAJR_PORT')


def guide_blocks(lang='bash'):
    """The fenced code blocks of docs/bringup.md in language ``lang``, as lists of lines."""
    blocks, cur, inside = [], None, False
    for line in GUIDE.read_text().splitlines():
        if line.startswith('```'):
            if not inside:
                inside = True
                cur = [] if line[3:].strip() == lang else None
            else:
                inside = False
                if cur is not None:
                    blocks.append(cur)
                cur = None
            continue
        if inside and cur is not None:
            cur.append(line)
    return blocks


def guide_commands(lang='bash'):
    """Every command line of the guide's ``lang`` blocks (comments, blank lines and the
    ``export`` lines of the conventions left out)."""
    out = []
    for block in guide_blocks(lang):
        for line in block:
            s = line.strip()
            if not s or s.startswith('#') or s.startswith('export '):
                continue
            out.append(s)
    return out


def G(command):
    """A command exactly as docs/bringup.md gives it (fails if the guide does not have it), so
    the tests run what the guide says. test_guide.py checks that every guide command is
    run through here somewhere."""
    assert command in guide_commands(), f'docs/bringup.md has no command {command!r}'
    return command


def truth_file(path, base, clamp=False, **params):
    """The emulator's "physical truth": the robot of params file ``base`` (on a fixed pivot
    when ``clamp``: the frame fixed to the table, the IR reading ``sensors.ir.mount_dz``) with
    dotted parameters overridden, as a plain params file."""
    import yaml
    from iajr_sim.params import config_to_parameters, load_config
    flat = config_to_parameters(load_config(base))
    if clamp:
        flat = {k: v for k, v in flat.items() if not k.startswith('body.')}
        flat['robot'] = 'fixed_pivot'
    flat.update(params)
    nested = {}
    for k, v in flat.items():
        d = nested
        parts = k.split('.')
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = v
    Path(path).write_text(yaml.safe_dump({'/**': {'ros__parameters': nested}}))
    return str(path)
