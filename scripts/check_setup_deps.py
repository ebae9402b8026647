#!/usr/bin/python3
"""Fails when a build uses a Debian package that the set-up script does not install.

  scripts/check_setup_deps.py [BUILD_DIR...] [--script SETUP_SCRIPT]
  (defaults: build, scripts/setup.sh)

A green build on a machine that already has a package hides a missing install step; this
finds it without a fresh machine. "Used" is every file of the system that a configured and
built tree depends on:
  1. the CMake package folders configure found (<Name>_DIR in CMakeCache.txt),
  2. the libraries and programs find_library / find_program / find modules found (FILEPATH),
  3. the system headers the compiler read (the *.o.d depfiles),
  4. the shared libraries the built programs and libraries load (ldd).
Each file maps to the package that owns it (dpkg's file lists). "Installed by the script" is
every package named in the script outside comments, with everything apt installs for them
without recommends (Depends and Pre-Depends; an alternative already chosen satisfies its
group, else apt takes the first), plus what debootstrap's minbase has (priority required).
A used file under /usr that no package owns is missing from a fresh machine too.
Exit 0 when nothing is missing, 1 when something is (each named with what uses it), 2 when
it cannot tell (no build, no script, no dpkg)."""
import glob
import os
import re
import subprocess
import sys

ARCH_LIB = "/usr/lib/x86_64-linux-gnu"
# Found when present, never required: CTest's helpers, FindOpenGL's GLU.
OPTIONAL_CACHE = {"COVERAGE_COMMAND", "GITCOMMAND", "MEMORYCHECK_COMMAND", "SITE", "OPENGL_glu_LIBRARY"}


def die(msg):
    print("check_setup_deps: " + msg)
    sys.exit(2)


def used_files(build):
    """{path: why} for every system file the build tree depends on."""
    cache = os.path.join(build, "CMakeCache.txt")
    if not os.path.exists(cache):
        die("no %s (configure and build first)" % cache)
    used = {}

    def use(path, why):
        if path.startswith("/usr/") or path.startswith("/lib"):
            used.setdefault(os.path.normpath(path), why)

    for line in open(cache, errors="replace"):
        line = line.strip()
        m = re.match(r"^(\w+)_DIR:PATH=(/.+)$", line)
        if m and os.path.isdir(m.group(2)):
            # a file inside the folder: folders such as /usr/share/cmake are shared
            files = sorted(glob.glob(os.path.join(m.group(2), "*onfig*.cmake")) or
                           glob.glob(os.path.join(m.group(2), "*.cmake")))
            if files:
                use(files[0], "find_package(%s)" % m.group(1))
        m = re.match(r"^(\w+):FILEPATH=(/.+)$", line)
        if m and not m.group(1).startswith("CMAKE_") and m.group(1) not in OPTIONAL_CACHE \
                and os.path.exists(m.group(2)):
            use(m.group(2), "found as %s" % m.group(1))
    depfiles = glob.glob(os.path.join(build, "**", "*.o.d"), recursive=True)
    if not depfiles:
        die("no depfiles under %s (build first)" % build)
    for dep in depfiles:
        text = open(dep, errors="replace").read().replace("\\\n", " ")
        for tok in text.split():
            if tok.startswith("/usr/") and not tok.startswith(("/usr/include/c++/", "/usr/lib/gcc/")):
                use(tok, "#include in %s" % os.path.relpath(dep, build))
    for binary in elf_files(build):
        p = subprocess.run(["ldd", binary], capture_output=True, text=True)
        for line in p.stdout.splitlines():
            m = re.match(r"^\s*\S+ => (/\S+) ", line)
            if m:
                use(m.group(1), "loaded by %s" % os.path.relpath(binary, build))
    return used


def elf_files(build):
    out = []
    for path in glob.glob(os.path.join(build, "**", "*"), recursive=True):
        if os.path.isfile(path) and not os.path.islink(path) and (os.access(path, os.X_OK) or ".so" in path):
            with open(path, "rb") as f:
                if f.read(4) == b"\x7fELF":
                    out.append(path)
    return out


def file_owners():
    """{path: {package}} from dpkg's file lists (what `dpkg -S` reads, read once)."""
    owners = {}
    info = "/var/lib/dpkg/info"
    lists = glob.glob(os.path.join(info, "*.list"))
    if not lists:
        die("no dpkg file lists in %s (not a Debian system?)" % info)
    for lst in lists:
        pkg = os.path.basename(lst)[:-len(".list")].split(":")[0]
        for line in open(lst, errors="replace"):
            owners.setdefault(line.rstrip("\n"), set()).add(pkg)
    return owners


def owners_of(path, owners):
    """The packages owning `path`, trying the names a merged /usr gives it and its target."""
    candidates = [path, os.path.realpath(path)]
    for c in list(candidates):
        if c.startswith("/usr/lib/") or c.startswith("/usr/bin/") or c.startswith("/usr/sbin/"):
            candidates.append(c[len("/usr"):])
        elif c.startswith("/lib") or c.startswith("/bin/") or c.startswith("/sbin/"):
            candidates.append("/usr" + c)
    for c in candidates:
        if c in owners:
            return owners[c]
    return set()


def script_packages(script):
    """Every word of the script, outside comments, that names a package dpkg knows."""
    if not os.path.exists(script):
        die("no set-up script %s" % script)
    text = "\n".join(re.sub(r"(^|\s)#.*$", "", line) for line in open(script))
    words = set(re.findall(r"[a-z0-9][a-z0-9+.-]+", text))
    known = subprocess.run(["dpkg-query", "-W", "-f=${Package}\\n"], capture_output=True, text=True).stdout.split()
    return words & set(known)


def hard_depends(pkgs):
    """{package: [[alternative, ...], ...]}: Depends and Pre-Depends groups of `pkgs` and of
    everything they reach, a virtual package replaced by its providers. One apt-cache run:
    each loads the whole package cache."""
    out, cur, group = {}, None, None
    p = subprocess.run(["apt-cache", "depends", "--recurse", "--no-recommends", "--no-suggests", "--no-conflicts",
                        "--no-breaks", "--no-replaces", "--no-enhances", *sorted(pkgs)],
                       capture_output=True, text=True)
    for raw in p.stdout.splitlines():
        if not raw.startswith(" "):
            cur = raw.strip().split(":")[0]
            out[cur], group = [], None
            continue
        line = raw.strip()
        if raw.startswith("    "):  # a provider of the virtual package named above
            if out[cur] and out[cur][-1] and out[cur][-1][-1].startswith("<"):
                out[cur][-1].insert(len(out[cur][-1]) - 1, line.split(":")[0])
            continue
        m = re.match(r"^(\|?)(Pre)?Depends: (.+)$", line)
        if not m:
            continue
        if group is None:
            group = []
            out[cur].append(group)
        group.append(m.group(3).split(":")[0])
        if not m.group(1):  # no '|': the group ends here
            group = None
    for groups in out.values():
        for g in groups:
            g[:] = [a for a in g if not a.startswith("<")]
    return out


def install_closure(listed):
    """What apt installs for `listed`: hard dependencies; an alternative already chosen
    satisfies its group, else the first one, as apt's resolver does (single-package groups
    are taken first, so that they can satisfy the alternatives)."""
    info = hard_depends(listed)
    closure, todo, deferred = set(), list(listed), []
    while todo or deferred:
        if not todo:
            todo = [g[0] for g in deferred if not any(a in closure for a in g)][:1]
            deferred = [g for g in deferred if not any(a in closure for a in g)]
            continue
        pkg = todo.pop()
        if pkg in closure:
            continue
        closure.add(pkg)
        for g in info.get(pkg, []):
            if len(g) == 1:
                todo.append(g[0])
            elif g:
                deferred.append(g)
    return closure


def minbase():
    """The packages debootstrap --variant=minbase installs: priority required, and apt."""
    p = subprocess.run(["dpkg-query", "-W", "-f=${Package} ${Priority} ${Essential}\\n"],
                       capture_output=True, text=True)
    base = {"apt"}
    for line in p.stdout.splitlines():
        f = line.split()
        if len(f) >= 2 and (f[1] == "required" or f[-1] == "yes"):
            base.add(f[0])
    return base


def main(argv):
    builds, script = [], "scripts/setup.sh"
    args = iter(argv)
    for a in args:
        if a == "--script":
            script = next(args, None) or die("--script needs a file")
        elif a.startswith("-"):
            die("unknown option %s (usage: check_setup_deps.py [BUILD_DIR...] [--script FILE])" % a)
        else:
            builds.append(a)
    builds = builds or ["build"]

    used = {}
    for b in builds:
        for path, why in used_files(b).items():
            used.setdefault(path, why)
    owners = file_owners()
    listed = script_packages(script)
    have = install_closure(listed) | minbase()

    missing, unowned, packages = {}, {}, set()
    for path, why in used.items():  # configure's findings first: they say why best
        pkgs = owners_of(path, owners)
        if not pkgs:
            unowned[path] = why
        elif not pkgs & have:
            missing.setdefault(" or ".join(sorted(pkgs)), (path, why))
        packages |= pkgs
    if missing or unowned:
        print("check_setup_deps: %s uses what %s does not install:" % (" ".join(builds), script))
        for pkg, (path, why) in sorted(missing.items()):
            print("  %-28s %s (%s)" % (pkg, why, path))
        for path, why in unowned.items():
            print("  %-28s %s (%s)" % ("(no Debian package)", why, path))
        return 1
    print("check_setup_deps: every package %s uses (%d) is installed by %s" %
          (" ".join(builds), len(packages), script))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
