/* A minimal FMI co-simulation master in C99, for FMI 2.0 (built with -DFMI_VERSION=2, the
 * default) or FMI 3.0 (-DFMI_VERSION=3): no Python in the process. It loads FMU binaries with
 * dlopen (Linux, macOS) or LoadLibrary (Windows), so that, cross-compiled, it runs the win64
 * and x86_64-windows binaries under Wine and the aarch64-linux ones under qemu-user.
 *
 * It runs what cosim/c_host.py plans from an SSP archive (the same exchange order as the
 * project master: along the signal flow, then every FMU steps), reading one plan file:
 *
 *   fmu <path of the unpacked binary> <guid | instantiation token> <instance name> <resources>
 *   start <fmu> <R|I|B> <value reference> <value>        (before ExitInitializationMode)
 *   connect <fmu> <value reference> <fmu> <value reference>   (Real; in exchange order)
 *   watch <fmu> <value reference> <column name>               (Real; written every step)
 *   run <step size> <steps>
 *
 * (fmu indices count from 0 in the order of the fmu lines; <resources>: a file URI for FMI
 * 2.0, a folder path for FMI 3.0). The result is a CSV on stdout: time and the watched columns.
 * The last line on stderr says how long the stepping took: "stepping: <seconds> s for <steps>
 * steps". Exit 1, with the FMU's message, on any status above Warning.
 */
#ifndef FMI_VERSION
#define FMI_VERSION 2
#endif
#define _POSIX_C_SOURCE 200809L
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif

#if FMI_VERSION == 3
#include "fmi3Functions.h"
typedef fmi3Instance Component;
typedef fmi3ValueReference Ref;
typedef fmi3Float64 Real;
typedef fmi3Status Status;
#define HOST "fmi3_host"
#else
#include "fmi2Functions.h"
typedef fmi2Component Component;
typedef fmi2ValueReference Ref;
typedef fmi2Real Real;
typedef fmi2Status Status;
#define HOST "fmi2_host"
#endif

#define MAX_FMUS 8
#define MAX_LINKS 4096

typedef struct {
    void *library;
    Component c;
    char name[128];
#if FMI_VERSION == 3
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3FreeInstanceTYPE *free_instance;
    fmi3EnterInitializationModeTYPE *enter;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3TerminateTYPE *terminate;
    fmi3GetFloat64TYPE *get_real;
    fmi3SetFloat64TYPE *set_real;
    fmi3SetInt32TYPE *set_integer;
    fmi3SetBooleanTYPE *set_boolean;
    fmi3DoStepTYPE *do_step;
#else
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2DoStepTYPE *do_step;
#endif
} Fmu;

typedef struct { int from, to; Ref from_vr, to_vr; } Link;

static Fmu fmus[MAX_FMUS];
static int n_fmus;
static Link links[MAX_LINKS], watches[MAX_LINKS];
static char watch_names[MAX_LINKS][96];
static int n_links, n_watches;

static void fail(const char *what, const char *detail)
{
    fprintf(stderr, HOST ": %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
    exit(1);
}

static void check(Status status, const Fmu *f, const char *call)
{
    if ((int)status > 1) {                   /* above Warning, in both versions */
        fprintf(stderr, HOST ": %s: %s returned status %d\n", f->name, call, (int)status);
        exit(1);
    }
}

/* ---------------------------------------------------------------------------- the platform */
static void *open_library(const char *path)
{
#ifdef _WIN32
    return (void *)LoadLibraryA(path);
#else
    return dlopen(path, RTLD_NOW | RTLD_LOCAL);
#endif
}

static const char *library_error(void)
{
#ifdef _WIN32
    static char text[64];
    snprintf(text, sizeof text, "LoadLibrary error %lu", (unsigned long)GetLastError());
    return text;
#else
    return dlerror();
#endif
}

static void *symbol(Fmu *f, const char *name)
{
#ifdef _WIN32
    void *p = (void *)GetProcAddress((HMODULE)f->library, name);
#else
    void *p = dlsym(f->library, name);
#endif
    if (p == NULL) fail("missing FMI function", name);
    return p;
}

static void close_library(void *library)
{
#ifdef _WIN32
    FreeLibrary((HMODULE)library);
#else
    dlclose(library);
#endif
}

static double seconds(void)
{
#ifdef _WIN32
    LARGE_INTEGER now, frequency;
    QueryPerformanceCounter(&now);
    QueryPerformanceFrequency(&frequency);
    return (double)now.QuadPart / (double)frequency.QuadPart;
#else
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
#endif
}

/* ---------------------------------------------------------------------------- FMI calls */
#define BIND(field, type, name) f->field = (type *)symbol(f, name)

#if FMI_VERSION == 3
static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)category;
    if (status >= fmi3Warning) fprintf(stderr, "%s: %s\n", env ? ((const Fmu *)env)->name : "?", message);
}

static void load(Fmu *f, const char *path, const char *token, const char *name, const char *resources)
{
    f->library = open_library(path);
    if (f->library == NULL) fail("cannot load", library_error());
    BIND(instantiate, fmi3InstantiateCoSimulationTYPE, "fmi3InstantiateCoSimulation");
    BIND(free_instance, fmi3FreeInstanceTYPE, "fmi3FreeInstance");
    BIND(enter, fmi3EnterInitializationModeTYPE, "fmi3EnterInitializationMode");
    BIND(exit_init, fmi3ExitInitializationModeTYPE, "fmi3ExitInitializationMode");
    BIND(terminate, fmi3TerminateTYPE, "fmi3Terminate");
    BIND(get_real, fmi3GetFloat64TYPE, "fmi3GetFloat64");
    BIND(set_real, fmi3SetFloat64TYPE, "fmi3SetFloat64");
    BIND(set_integer, fmi3SetInt32TYPE, "fmi3SetInt32");
    BIND(set_boolean, fmi3SetBooleanTYPE, "fmi3SetBoolean");
    BIND(do_step, fmi3DoStepTYPE, "fmi3DoStep");
    snprintf(f->name, sizeof f->name, "%s", name);
    f->c = f->instantiate(name, token, resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, f,
                          log_message, NULL);
    if (f->c == NULL) fail("fmi3InstantiateCoSimulation failed", name);
    check(f->enter(f->c, fmi3False, 0.0, 0.0, fmi3False, 0.0), f, "fmi3EnterInitializationMode");
}

static void get_real(Fmu *f, Ref vr, Real *x) { check(f->get_real(f->c, &vr, 1, x, 1), f, "fmi3GetFloat64"); }
static void set_real(Fmu *f, Ref vr, Real x) { check(f->set_real(f->c, &vr, 1, &x, 1), f, "fmi3SetFloat64"); }
static void set_integer(Fmu *f, Ref vr, long x)
{
    const fmi3Int32 v = (fmi3Int32)x;
    check(f->set_integer(f->c, &vr, 1, &v, 1), f, "fmi3SetInt32");
}
static void set_boolean(Fmu *f, Ref vr, int x)
{
    const fmi3Boolean v = x ? fmi3True : fmi3False;
    check(f->set_boolean(f->c, &vr, 1, &v, 1), f, "fmi3SetBoolean");
}
static void do_step(Fmu *f, double t, double h)
{
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    check(f->do_step(f->c, t, h, fmi3True, &event, &terminate, &early, &last), f, "fmi3DoStep");
}
#else
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)category;
    if (status >= fmi2Warning) fprintf(stderr, "%s: %s\n", instance ? instance : "?", message);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void load(Fmu *f, const char *path, const char *guid, const char *name, const char *uri)
{
    f->library = open_library(path);
    if (f->library == NULL) fail("cannot load", library_error());
    BIND(instantiate, fmi2InstantiateTYPE, "fmi2Instantiate");
    BIND(free_instance, fmi2FreeInstanceTYPE, "fmi2FreeInstance");
    BIND(setup, fmi2SetupExperimentTYPE, "fmi2SetupExperiment");
    BIND(enter, fmi2EnterInitializationModeTYPE, "fmi2EnterInitializationMode");
    BIND(exit_init, fmi2ExitInitializationModeTYPE, "fmi2ExitInitializationMode");
    BIND(terminate, fmi2TerminateTYPE, "fmi2Terminate");
    BIND(get_real, fmi2GetRealTYPE, "fmi2GetReal");
    BIND(set_real, fmi2SetRealTYPE, "fmi2SetReal");
    BIND(set_integer, fmi2SetIntegerTYPE, "fmi2SetInteger");
    BIND(set_boolean, fmi2SetBooleanTYPE, "fmi2SetBoolean");
    BIND(do_step, fmi2DoStepTYPE, "fmi2DoStep");
    snprintf(f->name, sizeof f->name, "%s", name);
    f->c = f->instantiate(name, fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False);
    if (f->c == NULL) fail("fmi2Instantiate failed", name);
    check(f->setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), f, "fmi2SetupExperiment");
    check(f->enter(f->c), f, "fmi2EnterInitializationMode");
}

static void get_real(Fmu *f, Ref vr, Real *x) { check(f->get_real(f->c, &vr, 1, x), f, "fmi2GetReal"); }
static void set_real(Fmu *f, Ref vr, Real x) { check(f->set_real(f->c, &vr, 1, &x), f, "fmi2SetReal"); }
static void set_integer(Fmu *f, Ref vr, long x)
{
    const fmi2Integer v = (fmi2Integer)x;
    check(f->set_integer(f->c, &vr, 1, &v), f, "fmi2SetInteger");
}
static void set_boolean(Fmu *f, Ref vr, int x)
{
    const fmi2Boolean v = x ? fmi2True : fmi2False;
    check(f->set_boolean(f->c, &vr, 1, &v), f, "fmi2SetBoolean");
}
static void do_step(Fmu *f, double t, double h) { check(f->do_step(f->c, t, h, fmi2True), f, "fmi2DoStep"); }
#endif

/* ---------------------------------------------------------------------------- the run */
static void exchange(void)
{
    for (int i = 0; i < n_links; ++i) {
        const Link *k = &links[i];
        Real x;
        get_real(&fmus[k->from], k->from_vr, &x);
        set_real(&fmus[k->to], k->to_vr, x);
    }
}

static void record(double t)
{
    printf("%.17g", t);
    for (int i = 0; i < n_watches; ++i) {
        Real x;
        get_real(&fmus[watches[i].from], watches[i].from_vr, &x);
        printf(",%.17g", x);
    }
    printf("\n");
}

static void run(double h, long steps)
{
    for (int i = 0; i < n_fmus; ++i) check(fmus[i].exit_init(fmus[i].c), &fmus[i], "ExitInitializationMode");
    printf("time");
    for (int i = 0; i < n_watches; ++i) printf(",%s", watch_names[i]);
    printf("\n");
    double stepping = 0.0;
    for (long k = 0; k <= steps; ++k) {
        const double t = (double)k * h;
        double t0 = seconds();
        exchange();
        stepping += seconds() - t0;
        record(t);
        if (k == steps) break;
        t0 = seconds();
        for (int i = 0; i < n_fmus; ++i) do_step(&fmus[i], t, h);
        stepping += seconds() - t0;
    }
    for (int i = 0; i < n_fmus; ++i) {
        fmus[i].terminate(fmus[i].c);
        fmus[i].free_instance(fmus[i].c);
        close_library(fmus[i].library);
    }
    fprintf(stderr, "stepping: %.9f s for %ld steps\n", stepping, steps);
}

static void start(int i, char type, Ref vr, const char *value)
{
    Fmu *f = &fmus[i];
    if (type == 'R') set_real(f, vr, strtod(value, NULL));
    else if (type == 'I') set_integer(f, vr, strtol(value, NULL, 10));
    else set_boolean(f, vr, strcmp(value, "0") != 0 && strcmp(value, "false") != 0);
}

static int fmu_index(int i)
{
    if (i < 0 || i >= n_fmus) fail("plan names an fmu that was not loaded", NULL);
    return i;
}

int main(int argc, char **argv)
{
    if (argc != 2) fail("usage: " HOST " PLAN", NULL);
    FILE *plan = fopen(argv[1], "r");
    if (plan == NULL) fail("cannot open the plan", argv[1]);
    char line[4096];
    while (fgets(line, sizeof line, plan)) {
        char a[2048], b[256], c[256], d[2048], type;
        int i, j;
        unsigned u, v;
        double h;
        long steps;
        if (sscanf(line, "fmu %2047s %255s %255s %2047s", a, b, c, d) == 4) {
            if (n_fmus == MAX_FMUS) fail("too many FMUs", NULL);
            load(&fmus[n_fmus++], a, b, c, d);
        } else if (sscanf(line, "start %d %c %u %255s", &i, &type, &u, b) == 4) {
            start(fmu_index(i), type, (Ref)u, b);
        } else if (sscanf(line, "connect %d %u %d %u", &i, &u, &j, &v) == 4) {
            if (n_links == MAX_LINKS) fail("too many connections", NULL);
            links[n_links++] = (Link){fmu_index(i), fmu_index(j), (Ref)u, (Ref)v};
        } else if (sscanf(line, "watch %d %u %95s", &i, &u, c) == 3) {
            if (n_watches == MAX_LINKS) fail("too many watched variables", NULL);
            snprintf(watch_names[n_watches], sizeof watch_names[0], "%s", c);
            watches[n_watches++] = (Link){fmu_index(i), 0, (Ref)u, 0};
        } else if (sscanf(line, "run %lf %ld", &h, &steps) == 2) {
            run(h, steps);
        } else if (line[0] != '\n' && line[0] != '\r' && line[0] != '#') {
            fail("cannot read plan line", line);
        }
    }
    fclose(plan);
    return 0;
}
