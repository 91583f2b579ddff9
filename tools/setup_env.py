#!/usr/bin/env python3
"""Set up the embedded ROS 2 Jazzy runtime in .venv, idempotently.

Steps, each skipped when its stamp matches (a second run installs nothing):
  1. .venv with Python 3.11 (refuses any other interpreter, naming the version needed);
  2. the dependencies pinned in pyproject.toml (ROS 2 Jazzy wheels, Exudyn, Pinocchio, ...);
  3. exucobot_interfaces built from its .msg files by rosidl (CMake) and installed into .venv;
  4. exucobot_bridge and exucobot_vr installed in editable mode (console scripts in .venv/bin).

Usage: python3 tools/setup_env.py [--venv PATH] [--force]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REQUIRED_PYTHON = (3, 11)
PYTHON_PACKAGES = ("exucobot_bridge", "exucobot_vr")
WHEEL_FIXES = ROOT / "tools" / "cmake" / "wheel_export_fixes.cmake"


class SetupError(Exception):
    """A setup step failed; the message says which and why."""


def log(message: str) -> None:
    print(f"[setup] {message}", flush=True)


def digest(*items: str | Path) -> str:
    h = hashlib.sha256()
    for item in items:
        if isinstance(item, Path):
            files = sorted(p for p in item.rglob("*") if p.is_file()) if item.is_dir() else [item]
            for f in files:
                h.update(str(f.relative_to(ROOT)).encode())
                h.update(f.read_bytes())
        else:
            h.update(item.encode())
    return h.hexdigest()


def stamp_matches(stamp: Path, value: str) -> bool:
    return stamp.is_file() and stamp.read_text().strip() == value


def check_python() -> None:
    if sys.version_info[:2] != REQUIRED_PYTHON:
        need = ".".join(map(str, REQUIRED_PYTHON))
        have = ".".join(map(str, sys.version_info[:3]))
        raise SetupError(
            f"Python {need} is needed (the ROS 2 Jazzy wheels are built for cp311), "
            f"but {sys.executable} is Python {have}; run with PYTHON=python{need}"
        )


def run(cmd: list[str], what: str, env: dict[str, str] | None = None, cwd: Path | None = None,
        quiet: bool = False) -> str:
    proc = subprocess.run(cmd, env=env, cwd=cwd, text=True, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT)
    if proc.returncode != 0:
        print(proc.stdout, file=sys.stderr)
        raise SetupError(f"{what} failed (exit {proc.returncode}): {' '.join(cmd[:4])} ...")
    if not quiet:
        lines = [ln for ln in proc.stdout.splitlines()
                 if ln and "is ignored: it is neither" not in ln]
        for ln in lines[-3:]:
            print(f"    {ln}")
    return proc.stdout


def pip_install(venv_python: Path, args: list[str], what: str) -> None:
    cmd = [str(venv_python), "-m", "pip", "install", "--disable-pip-version-check", *args]
    proc = subprocess.run(cmd, text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    if proc.returncode == 0:
        return
    out = proc.stdout
    missing = re.findall(r"No matching distribution found for (\S+)", out)
    unreachable = re.search(r"Max retries exceeded|Failed to establish a new connection|"
                            r"Temporary failure in name resolution|Network is unreachable", out)
    tail = "\n".join(out.strip().splitlines()[-8:])
    if missing or unreachable:
        names = ", ".join(missing) or "the requested packages"
        raise SetupError(
            f"{what}: could not fetch {names} from the package index "
            f"(is PyPI reachable from this machine?)\n--- pip said ---\n{tail}"
        )
    raise SetupError(f"{what} failed (pip exit {proc.returncode})\n--- pip said ---\n{tail}")


def pinned_requirements() -> list[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    deps = list(project["project"]["dependencies"])
    unpinned = [d for d in deps if "==" not in d]
    if unpinned:
        raise SetupError(f"pyproject.toml: dependencies must be pinned with ==: {unpinned}")
    return deps


def system_packages() -> list[tuple[str, str]]:
    """(Debian package, command it provides) pairs from tools/system_packages.txt."""
    pairs = []
    for n, line in enumerate((ROOT / "tools" / "system_packages.txt").read_text().splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.split()
        if len(fields) != 2:
            raise SetupError(f"tools/system_packages.txt:{n}: expected `package command`, "
                             f"got {line!r}")
        pairs.append((fields[0], fields[1]))
    return pairs


def ensure_system_packages() -> None:
    """Install the Debian packages the tests need (Xvfb, nftables, ...) when they are missing."""
    missing = [pkg for pkg, command in system_packages() if shutil.which(command) is None]
    if not missing:
        log("system packages: present")
        return
    if os.geteuid() != 0 or shutil.which("apt-get") is None:
        log(f"system packages: missing {', '.join(missing)} (not root or no apt-get); "
            "the tests that need them are skipped with that reason")
        return
    log(f"system packages: installing {', '.join(missing)} with apt-get")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    update = subprocess.run(["apt-get", "update", "-qq"], env=env, capture_output=True, text=True)
    if update.returncode != 0:
        raise SetupError(f"apt-get update failed: {update.stderr.strip()[-400:]}")
    install = subprocess.run(["apt-get", "install", "-y", "-qq", "--no-install-recommends",
                              *missing], env=env, capture_output=True, text=True)
    if install.returncode != 0:
        raise SetupError(f"could not install {', '.join(missing)} with apt-get: "
                         f"{install.stderr.strip()[-400:]}")


def ensure_venv(venv: Path) -> Path:
    python = venv / "bin" / "python"
    if not python.exists():
        log(f"creating {venv}")
        run([sys.executable, "-m", "venv", str(venv)], "creating the venv", quiet=True)
    version = subprocess.run([str(python), "-c", "import sys; print(sys.version_info[:2])"],
                             text=True, capture_output=True).stdout.strip()
    if version != str(REQUIRED_PYTHON):
        raise SetupError(f"{venv} holds Python {version}, {REQUIRED_PYTHON} is needed; "
                         f"remove {venv} and run again")
    return python


def ensure_dependencies(venv: Path, python: Path, force: bool) -> None:
    reqs = pinned_requirements()
    stamp = venv / ".exucobot" / "deps.sha256"
    value = digest(*reqs)
    if not force and stamp_matches(stamp, value):
        log("dependencies: up to date")
        return
    log(f"dependencies: installing {len(reqs)} pinned packages (ROS 2 Jazzy wheels, Exudyn, ...)")
    pip_install(python, ["--quiet", *reqs], "installing the pinned dependencies")
    stamp.parent.mkdir(parents=True, exist_ok=True)
    stamp.write_text(value)


def build_env(venv: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    # rosidl finds its type supports through the ament index of the prefix the wheels form.
    env["AMENT_PREFIX_PATH"] = str(venv)
    env["CMAKE_PREFIX_PATH"] = str(venv)
    env.pop("PYTHONPATH", None)
    return env


def interface_cmake_args(venv: Path, python: Path, prefix: Path) -> list[str]:
    """CMake arguments that build a rosidl package against the Jazzy wheels in `venv`."""
    query = ("import sysconfig, numpy; print(sysconfig.get_paths()['include']); "
             "print(numpy.get_include())")
    env = build_env(venv)
    env["_ROS_WHEELS_BOOTSTRAP_COMPLETE"] = "1"  # no re-exec for a plain query
    py_inc, np_inc = subprocess.run([str(python), "-c", query], text=True, capture_output=True,
                                    check=True, env=env).stdout.split()
    return [
        f"-DCMAKE_PREFIX_PATH={venv}",
        f"-DCMAKE_INSTALL_PREFIX={prefix}",
        f"-DPython3_EXECUTABLE={python}",
        "-DBUILD_TESTING=OFF",
        f"-DCMAKE_PROJECT_INCLUDE={WHEEL_FIXES}",
        f"-DEXUCOBOT_PYTHON_INCLUDE_DIR={py_inc}",
        f"-DEXUCOBOT_NUMPY_INCLUDE_DIR={np_inc}",
    ]


def build_interfaces(venv: Path, python: Path, source: Path, build: Path, prefix: Path) -> None:
    """Configure, build and install a rosidl interface package; rosidl's own errors are shown."""
    if shutil.which("cmake") is None:
        raise SetupError("cmake is not installed; it is needed to build exucobot_interfaces "
                         "(apt install cmake)")
    env = build_env(venv)
    build.mkdir(parents=True, exist_ok=True)
    what = f"building {source.name} (rosidl's error is shown above)"
    run(["cmake", "-S", str(source), "-B", str(build), *interface_cmake_args(venv, python, prefix)],
        what, env=env, quiet=True)
    run(["cmake", "--build", str(build), "-j", str(os.cpu_count() or 2)], what, env=env, quiet=True)
    run(["cmake", "--install", str(build)], what, env=env, quiet=True)


def ensure_interfaces(venv: Path, python: Path, force: bool) -> None:
    source = ROOT / "exucobot_interfaces"
    stamp = venv / ".exucobot" / "interfaces.sha256"
    value = digest(source, WHEEL_FIXES, str(venv), *pinned_requirements())
    if not force and stamp_matches(stamp, value):
        log("exucobot_interfaces: up to date")
        return
    log("exucobot_interfaces: generating and building messages with rosidl")
    build = ROOT / "build" / "exucobot_interfaces"
    shutil.rmtree(build, ignore_errors=True)
    build_interfaces(venv, python, source, build, venv)
    stamp.write_text(value)


def ensure_python_packages(venv: Path, python: Path, force: bool) -> None:
    stamp = venv / ".exucobot" / "python_packages.sha256"
    files: list[str | Path] = [str(venv), Path(__file__).resolve()]
    for pkg in PYTHON_PACKAGES:
        files += [ROOT / pkg / "setup.py", ROOT / pkg / "setup.cfg", ROOT / pkg / "package.xml"]
        # the names of the share files (linked one by one): a new one is installed too
        files += sorted(str(f.relative_to(ROOT)) for name in ("config", "launch", "data")
                        for f in (ROOT / pkg / name).rglob("*") if f.is_file())
    value = digest(*files)
    if not force and stamp_matches(stamp, value):
        log("exucobot_bridge, exucobot_vr: up to date")
        return
    log("exucobot_bridge, exucobot_vr: installing in editable mode")
    args = ["--quiet", "--no-deps", "--no-build-isolation"]
    for pkg in PYTHON_PACKAGES:
        args += ["-e", str(ROOT / pkg)]
    pip_install(python, args, "installing exucobot_bridge and exucobot_vr")
    for pkg in PYTHON_PACKAGES:
        install_ament_layout(venv, pkg)
    stamp.write_text(value)


def _link_tree(source: Path, destination: Path) -> None:
    """Real directories with a symlink per file: editable like a linked directory, but found by
    `ros2 launch <pkg> <file>` (ros2launch looks with os.walk, which does not follow directory
    symlinks: a linked launch/ directory made every launch file "not found")."""
    for directory, _, files in os.walk(source):
        here = destination / Path(directory).relative_to(source)
        here.mkdir(parents=True, exist_ok=True)
        for name in files:
            (here / name).symlink_to(Path(directory) / name)


def install_ament_layout(venv: Path, pkg: str) -> None:
    """Give an editable ament_python package the layout colcon gives it on a Jazzy install.

    `pip install -e` honours setup.cfg's script_dir (scripts land in lib/<pkg>/, where
    `ros2 run` looks) but skips data_files; this adds the ament index marker, share/<pkg>/
    (package.xml linked; config, launch, data as directories whose files are linked to the
    source tree) and a console script in bin/ for each executable, so `.venv/bin/<executable>`
    works like `ros2 run <pkg> <executable>`.
    """
    source = ROOT / pkg
    index = venv / "share" / "ament_index" / "resource_index" / "packages"
    index.mkdir(parents=True, exist_ok=True)
    (index / pkg).write_text("")
    share = venv / "share" / pkg
    share.mkdir(parents=True, exist_ok=True)
    for name in ("package.xml", "config", "launch", "data"):
        target, link = source / name, share / name
        if link.is_symlink() or link.is_file():
            link.unlink()
        elif link.is_dir():
            shutil.rmtree(link)
        if target.is_dir():
            _link_tree(target.resolve(), link)
        elif target.exists():
            link.symlink_to(target.resolve())
    lib = venv / "lib" / pkg
    for exe in sorted(lib.iterdir()) if lib.is_dir() else []:
        link = venv / "bin" / exe.name
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(Path("..") / "lib" / pkg / exe.name)


FOXGLOVE_DECODE = ROOT / "tools" / "foxglove_decode"


def ensure_foxglove_decoder(force: bool) -> None:
    """Foxglove's decoding libraries for the recording test (tools/foxglove_decode: `npm ci`
    from its lock file, again when the lock file changes). Without npm the step is skipped
    and named; the test that needs it says so."""
    lock = FOXGLOVE_DECODE / "package-lock.json"
    stamp = FOXGLOVE_DECODE / "node_modules" / ".exucobot-stamp"
    value = digest(lock)
    if not force and stamp_matches(stamp, value):
        return
    npm = shutil.which("npm")
    if npm is None:
        log("foxglove decoder: npm not found; the Foxglove decoding test is skipped")
        return
    log("foxglove decoder: npm ci (pinned by tools/foxglove_decode/package-lock.json)")
    run([npm, "ci", "--no-audit", "--no-fund", "--loglevel=error"],
        "installing Foxglove's decoders from the npm registry", cwd=FOXGLOVE_DECODE, quiet=True)
    stamp.write_text(value)


WEB_VIEWER = ROOT / "exucobot_vr" / "web"
EMULATED_HEADSET = ROOT / "exucobot_vr" / "test" / "vr_web_browser" / "emulated_headset"


def web_sources(directory: Path) -> list[Path]:
    """What a built page depends on: the lock file, the build script, the page's sources."""
    return [p for p in (directory / "package-lock.json", directory / "package.json",
                        directory / "build.mjs", directory / "index.html") if p.is_file()] + \
        sorted((directory / "src").glob("*.js"))


def ensure_web_viewer(force: bool) -> None:
    """The headset view's page (exucobot_vr/web: three.js, esbuild) and the browser tests'
    emulated headset (iwer, for the page under test only): `npm ci` from each lock file, then
    `npm run build` into its dist/ (vr_sync serves exucobot_vr/web/dist); again when a source
    or a lock file changes. Without npm the step is skipped and named; vr_sync's web viewer
    then refuses to start, naming the missing bundle, and the browser tests fail saying so."""
    for directory, what in ((WEB_VIEWER, "web viewer (three.js)"),
                            (EMULATED_HEADSET, "emulated headset for the tests (iwer)")):
        stamp = directory / "dist" / ".exucobot-stamp"
        value = digest(*web_sources(directory))
        if not force and stamp_matches(stamp, value):
            continue
        npm = shutil.which("npm")
        if npm is None:
            log(f"{what}: npm not found; not built")
            continue
        log(f"{what}: npm ci and build (pinned by "
            f"{(directory / 'package-lock.json').relative_to(ROOT)})")
        run([npm, "ci", "--no-audit", "--no-fund", "--loglevel=error"],
            f"installing the {what} from the npm registry", cwd=directory, quiet=True)
        run([npm, "run", "build", "--silent"], f"building the {what}", cwd=directory,
            quiet=True)
        stamp.write_text(value)


ACTIVATE_MARKER = "# exucobot: what the ros2 CLI and launch read (tools/setup_env.py)"
ROS_ENV = ("AMENT_PREFIX_PATH", "ROS_DISTRO", "ROS_VERSION", "ROS_PYTHON_VERSION")


def ensure_activate_sets_ros_env(venv: Path) -> None:
    """`source .venv/bin/activate` also sets what a ROS 2 setup.bash sets for the tools
    (ament_index: AMENT_PREFIX_PATH = the venv, prepended; ROS_DISTRO jazzy, ROS_VERSION 2,
    ROS_PYTHON_VERSION 3), and `deactivate` restores the values from before. Bash/zsh's
    activate script only; idempotent (a marker line)."""
    activate = venv / "bin" / "activate"
    text = activate.read_text()
    if ACTIVATE_MARKER in text:
        return
    head = "deactivate () {\n"
    if head not in text:
        raise SetupError(f"{activate}: no 'deactivate () {{' to extend; is this a venv made by "
                         "python -m venv?")
    restore = "".join(
        f'    if [ -n "${{_EXUCOBOT_OLD_{name}+x}}" ] ; then\n'
        f'        if [ -n "${{_EXUCOBOT_OLD_{name}}}" ] ; then '
        f'export {name}="$_EXUCOBOT_OLD_{name}"; else unset {name}; fi\n'
        f"        unset _EXUCOBOT_OLD_{name}\n    fi\n" for name in ROS_ENV)
    values = {"AMENT_PREFIX_PATH": f"{venv}${{AMENT_PREFIX_PATH:+:${{AMENT_PREFIX_PATH}}}}",
              "ROS_DISTRO": "jazzy", "ROS_VERSION": "2", "ROS_PYTHON_VERSION": "3"}
    sets = "".join(f'_EXUCOBOT_OLD_{name}="${{{name}-}}"\nexport {name}="{value}"\n'
                   for name, value in values.items())
    text = text.replace(head, head + restore, 1) + f"\n{ACTIVATE_MARKER}\n{sets}"
    activate.write_text(text)
    log("venv activate: sets AMENT_PREFIX_PATH and ROS_DISTRO for the ros2 CLI")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--venv", type=Path, default=ROOT / ".venv")
    parser.add_argument("--force", action="store_true", help="redo every step")
    args = parser.parse_args()
    try:
        check_python()
        ensure_system_packages()
        venv = args.venv.resolve()
        python = ensure_venv(venv)
        ensure_activate_sets_ros_env(venv)
        ensure_dependencies(venv, python, args.force)
        ensure_interfaces(venv, python, args.force)
        ensure_python_packages(venv, python, args.force)
        ensure_foxglove_decoder(args.force)
        ensure_web_viewer(args.force)
    except SetupError as exc:
        print(f"[setup] ERROR: {exc}", file=sys.stderr)
        return 1
    log("ready")
    return 0


if __name__ == "__main__":
    sys.exit(main())
