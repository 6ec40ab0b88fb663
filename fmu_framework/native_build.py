"""Build a native FMU (C, no Python inside) from an FmuSpec: the same variable table and C
kernels as the pythonfmu flavour (fmu_framework.build), behind the project's FMI layers
(``fmu_framework/c``: fmu_instance.c under fmi2.c or fmi3.c).

The build generates the variable tables and the model description (native_description), a
GUID / instantiation token from the description and the sources (the two flavours differ, and
a rebuild of the same sources gives the same token), and writes the FMU with:

* its binaries: FMI 2.0 ``linux64`` with the system C compiler, ``win64`` and ``darwin64``
  cross-compiled with ``ziglang`` where it is installed; FMI 3.0 ``x86_64-linux``,
  ``aarch64-linux``, ``x86_64-windows``, ``x86_64-darwin`` and ``aarch64-darwin``;
* every source and header under ``sources/`` (FMI 2.0: listed in ``<SourceFiles>``; FMI 3.0:
  ``sources/buildDescription.xml``), so that ``fmpy compile`` or any importer can rebuild it
  for another platform. The FMI headers come from the installed fmpy.
"""
from __future__ import annotations

import hashlib
import os
import uuid
import warnings
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from .atomic import PathLike, atomic_output
from .build import FmuSpec
from .compiler import NativeBuildError, cached, compile_c
from .native_description import build_description, model_description, variables_header, variables_source

FRAMEWORK = Path(__file__).with_name("c")
FRAMEWORK_HEADERS = ("fmu_model.h", "fmu_table.h", "wrap_angle.h")


@dataclass(frozen=True)
class Platform:
    """One binary of an FMU: its folder under ``binaries/``, the file suffix, and the compiler
    target (None: the system C compiler)."""
    folder: str
    suffix: str
    target: str | None


@dataclass(frozen=True)
class FmiVersion:
    """What differs between FMI 2.0 and 3.0 in a native FMU: its FMI layer, the standard's
    headers, its platforms (the first is this machine's, built with the system C compiler)."""
    number: int
    layer: str
    headers: tuple[str, ...]
    platforms: dict[str, Platform]


FMI2 = FmiVersion(2, "fmi2.c", ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"), {
    "linux64": Platform("linux64", ".so", None),
    "win64": Platform("win64", ".dll", "x86_64-windows-gnu"),
    "darwin64": Platform("darwin64", ".dylib", "x86_64-macos")})
FMI3 = FmiVersion(3, "fmi3.c", ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"), {
    "x86_64-linux": Platform("x86_64-linux", ".so", None),
    "aarch64-linux": Platform("aarch64-linux", ".so", "aarch64-linux-gnu"),
    "x86_64-windows": Platform("x86_64-windows", ".dll", "x86_64-windows-gnu"),
    "x86_64-darwin": Platform("x86_64-darwin", ".dylib", "x86_64-macos"),
    "aarch64-darwin": Platform("aarch64-darwin", ".dylib", "aarch64-macos")})
VERSIONS = {2: FMI2, 3: FMI3}
#: FMI 2.0's platforms, by folder (the tests check the cross-compiled ones)
PLATFORMS = FMI2.platforms


def messages_header() -> str:
    """fmu_messages.h: the framework's refusal texts (table.MESSAGES) as MSG_* formats."""
    from . import cgen, table
    return cgen.header("fmu_framework/table.py MESSAGES", cgen.messages(table.MESSAGES))


def fmi_headers(version: FmiVersion = FMI2) -> Path:
    """The FMI headers of the installed fmpy (``fmpy/c-code``): the standard's, not copies."""
    import fmpy
    folder = Path(fmpy.__file__).with_name("c-code")
    missing = [h for h in version.headers if not (folder / h).exists()]
    if missing:
        raise NativeBuildError(f"the installed fmpy has no {', '.join(missing)} in {folder}")
    return folder


def native_guid(spec: FmuSpec, sizes: dict, default_experiment: dict, sources: dict[str, bytes],
                version: FmiVersion = FMI2) -> str:
    """A GUID (instantiation token) from the description without it and the sources: the same
    build, the same token."""
    digest = hashlib.sha256(model_description(spec, sizes, "", default_experiment, tuple(sorted(sources)),
                                              version.number))
    for name in sorted(sources):
        digest.update(name.encode() + b"\0" + sources[name])
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}"


def fmu_sources(spec: FmuSpec, sizes: dict, version: FmiVersion = FMI2) -> tuple[dict[str, bytes], tuple[str, ...]]:
    """({file name: content} of every file under sources/ but the generated tables, the C files
    to compile, in order)."""
    model_sources = spec.c_sources or ()
    framework = ("fmu_instance.c", version.layer)
    files = {name: (FRAMEWORK / name).read_bytes() for name in framework + FRAMEWORK_HEADERS}
    headers = fmi_headers(version)
    files.update({name: (headers / name).read_bytes() for name in version.headers})
    for path in model_sources:
        files[path.name] = path.read_bytes()
        header = path.with_suffix(".h")
        if header.exists():
            files[header.name] = header.read_bytes()
    for name, text in (spec.c_headers(sizes) if spec.c_headers else {}).items():
        files[name] = text.encode()
    return files, framework + ("fmu_variables.c",) + tuple(p.name for p in model_sources)


def compile_binary(files: dict[str, bytes], compiled: tuple[str, ...], identifier: str, platform: Platform,
                   cc: str | None = None, extra_flags: tuple[str, ...] = (), only_cached: bool = False) -> Path | None:
    """The FMU binary of ``files`` (every source and header; ``compiled``: the C files, in
    order) for ``platform``, by the one compile path (fmu_framework.compiler, purpose "fmu":
    C99, -O2, IEEE arithmetic kept, only the FMI functions exported; cached by content): the
    system C compiler for this machine's (``cc``, else $CC, else ``cc``), ``python -m ziglang
    cc`` with the platform's target otherwise. Returns the binary's path in the cache (with
    ``only_cached``: where the cache holds it already, else None, compiling nothing)."""
    if only_cached:
        return cached(files, compiled, f"{identifier}{platform.suffix}", "fmu", platform.target, extra_flags, cc=cc)
    return compile_c(files, compiled, f"{identifier}{platform.suffix}", "fmu", platform.target, extra_flags,
                     cc=cc, what=f"{identifier} for {platform.folder}")


def cross_compiler_available() -> bool:
    """Whether ``python -m ziglang`` runs here (the cross-compiler, from PyPI)."""
    try:
        import ziglang  # noqa: F401
    except ImportError:
        return False
    return True


def default_platforms(version: FmiVersion = FMI2) -> tuple[str, ...]:
    """This machine's platform, and the others where ziglang is installed (else a warning)."""
    platforms = tuple(version.platforms)
    if cross_compiler_available():
        return platforms
    warnings.warn(f"ziglang is not installed: the native FMI {version.number}.0 FMUs get {platforms[0]} "
                  "binaries only (pip install ziglang to cross-compile the others)", stacklevel=3)
    return platforms[:1]


#: ``platforms`` of :func:`build_native_fmu`: this machine's binary, and the others only where
#: the compile cache holds them already (what ``make run`` builds: nothing cross-compiled)
HOST_AND_CACHED = "host+cached"


def _binaries(files: dict[str, bytes], compiled: tuple[str, ...], identifier: str, version: FmiVersion,
              platforms: tuple[str, ...] | str | None, cc: str | None, cflags: tuple[str, ...]) -> dict[str, Path]:
    """{platform folder: binary} of the FMU, the compilers run in parallel; a cross-compile
    that fails is warned of, naming the target (this machine's raises)."""
    only_cached = platforms == HOST_AND_CACHED
    names = tuple(version.platforms) if only_cached else platforms or default_platforms(version)
    chosen = [version.platforms[name] for name in names]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        futures = {p.folder: pool.submit(compile_binary, files, compiled, identifier, p, cc, cflags,
                                         only_cached and p.target is not None) for p in chosen}
    binaries = {}
    for platform in chosen:
        try:
            binary = futures[platform.folder].result()
        except NativeBuildError as exc:
            if platform.target is None:
                raise
            warnings.warn(f"{exc}; {identifier}.fmu goes on without {platform.folder}", stacklevel=3)
            continue
        if binary is not None:
            binaries[platform.folder] = binary
    return binaries


def build_native_fmu(spec: FmuSpec, dest: PathLike, n_links: int, default_experiment: dict,
                     platforms: tuple[str, ...] | str | None = None, cc: str | None = None,
                     cflags: tuple[str, ...] = (), fmi_version: int = 2, **options) -> Path:
    """Build ``dest``, the native FMI 2.0 (``fmi_version`` 2) or FMI 3.0 (3) co-simulation FMU of
    ``spec`` for a snake of ``n_links`` links (``options``: the spec's build-time sizes, e.g.
    patches, pegs). Binaries: ``platforms`` (default :func:`default_platforms`; or
    :data:`HOST_AND_CACHED`); a cross-compile
    that fails is warned about, naming the target, and the build goes on; NativeBuildError where
    this machine's does not compile. ``cflags``: more compiler flags (e.g. the sanitizers of
    scripts/sanitize_native.py)."""
    if spec.c_sources is None:
        raise NativeBuildError(f"{spec.identifier} has no C model: build its pythonfmu flavour")
    refusal = spec.native_refusal(options) if spec.native_refusal else None
    if refusal:
        raise NativeBuildError(f"{spec.identifier}: {refusal}; build the pythonfmu flavour "
                               "(fmu_framework.build.build_fmu), the home of Python extensions")
    version = VERSIONS[fmi_version]
    sizes = spec.sizes(spec.check_links(n_links), **{k: v for k, v in options.items()
                                                      if k not in ("kernel", "wrapper")})
    files, compiled = fmu_sources(spec, sizes, version)
    guid = native_guid(spec, sizes, default_experiment, files, version)
    files["fmu_variables.h"] = variables_header(spec, sizes, guid).encode()
    files["fmu_variables.c"] = variables_source(spec, sizes).encode()
    files["fmu_messages.h"] = messages_header().encode()
    if version is FMI3:
        files["buildDescription.xml"] = build_description(spec.identifier, compiled)
    description = model_description(spec, sizes, guid, default_experiment, compiled, version.number)
    binaries = _binaries(files, compiled, spec.identifier, version, platforms, cc, cflags)
    with atomic_output(dest) as partial, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", description)
        for name, path in binaries.items():
            z.write(path, f"binaries/{name}/{spec.identifier}{version.platforms[name].suffix}")
        for name in sorted(files):
            z.writestr(f"sources/{name}", files[name])
    return Path(dest)
