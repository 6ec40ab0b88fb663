/* A minimal FMI 2.0 co-simulation master in C99: no Python in the process.
 *
 * It runs what cosim/c_host.py plans from an SSP archive (the same exchange order as the
 * project master: along the signal flow, then every FMU steps), reading one plan file:
 *
 *   fmu <path of the unpacked binary> <guid> <instance name> <resource URI>
 *   start <fmu> <R|I|B> <value reference> <value>        (before ExitInitializationMode)
 *   connect <fmu> <value reference> <fmu> <value reference>   (Real; in exchange order)
 *   watch <fmu> <value reference> <column name>               (Real; written every step)
 *   run <step size> <steps>
 *
 * (fmu indices count from 0 in the order of the fmu lines). The result is a CSV on stdout:
 * time and the watched columns. The last line on stderr says how long the stepping took:
 * "stepping: <seconds> s for <steps> steps". Exit 1, with the FMU's message, on any status
 * above fmi2Warning.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

#define MAX_FMUS 8
#define MAX_LINKS 4096

typedef struct {
    void *library;
    fmi2Component c;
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
    char name[128];
} Fmu;

typedef struct { int from, to; fmi2ValueReference from_vr, to_vr; } Link;

static Fmu fmus[MAX_FMUS];
static int n_fmus;
static Link links[MAX_LINKS], watches[MAX_LINKS];
static char watch_names[MAX_LINKS][96];
static int n_links, n_watches;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)category;
    if (status >= fmi2Warning) fprintf(stderr, "%s: %s\n", instance ? instance : "?", message);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void fail(const char *what, const char *detail)
{
    fprintf(stderr, "fmi2_host: %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
    exit(1);
}

static void check(fmi2Status status, const Fmu *f, const char *call)
{
    if (status > fmi2Warning) {
        fprintf(stderr, "fmi2_host: %s: %s returned status %d\n", f->name, call, (int)status);
        exit(1);
    }
}

static void *symbol(Fmu *f, const char *name)
{
    void *p = dlsym(f->library, name);
    if (p == NULL) fail("missing FMI function", name);
    return p;
}

static void load(Fmu *f, const char *path, const char *guid, const char *name, const char *uri)
{
    f->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (f->library == NULL) fail("cannot load", dlerror());
    f->instantiate = (fmi2InstantiateTYPE *)symbol(f, "fmi2Instantiate");
    f->free_instance = (fmi2FreeInstanceTYPE *)symbol(f, "fmi2FreeInstance");
    f->setup = (fmi2SetupExperimentTYPE *)symbol(f, "fmi2SetupExperiment");
    f->enter = (fmi2EnterInitializationModeTYPE *)symbol(f, "fmi2EnterInitializationMode");
    f->exit_init = (fmi2ExitInitializationModeTYPE *)symbol(f, "fmi2ExitInitializationMode");
    f->terminate = (fmi2TerminateTYPE *)symbol(f, "fmi2Terminate");
    f->get_real = (fmi2GetRealTYPE *)symbol(f, "fmi2GetReal");
    f->set_real = (fmi2SetRealTYPE *)symbol(f, "fmi2SetReal");
    f->set_integer = (fmi2SetIntegerTYPE *)symbol(f, "fmi2SetInteger");
    f->set_boolean = (fmi2SetBooleanTYPE *)symbol(f, "fmi2SetBoolean");
    f->do_step = (fmi2DoStepTYPE *)symbol(f, "fmi2DoStep");
    snprintf(f->name, sizeof f->name, "%s", name);
    f->c = f->instantiate(name, fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False);
    if (f->c == NULL) fail("fmi2Instantiate failed", name);
    check(f->setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), f, "fmi2SetupExperiment");
    check(f->enter(f->c), f, "fmi2EnterInitializationMode");
}

static void exchange(void)
{
    for (int i = 0; i < n_links; ++i) {
        const Link *k = &links[i];
        fmi2Real x;
        check(fmus[k->from].get_real(fmus[k->from].c, &k->from_vr, 1, &x), &fmus[k->from], "fmi2GetReal");
        check(fmus[k->to].set_real(fmus[k->to].c, &k->to_vr, 1, &x), &fmus[k->to], "fmi2SetReal");
    }
}

static void record(double t)
{
    printf("%.17g", t);
    for (int i = 0; i < n_watches; ++i) {
        fmi2Real x;
        const Link *w = &watches[i];
        check(fmus[w->from].get_real(fmus[w->from].c, &w->from_vr, 1, &x), &fmus[w->from], "fmi2GetReal");
        printf(",%.17g", x);
    }
    printf("\n");
}

static void run(double h, long steps)
{
    for (int i = 0; i < n_fmus; ++i) check(fmus[i].exit_init(fmus[i].c), &fmus[i], "fmi2ExitInitializationMode");
    printf("time");
    for (int i = 0; i < n_watches; ++i) printf(",%s", watch_names[i]);
    printf("\n");
    struct timespec t0, t1;
    double stepping = 0.0;
    for (long k = 0; k <= steps; ++k) {
        const double t = (double)k * h;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        exchange();
        clock_gettime(CLOCK_MONOTONIC, &t1);
        stepping += (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        record(t);
        if (k == steps) break;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (int i = 0; i < n_fmus; ++i) check(fmus[i].do_step(fmus[i].c, t, h, fmi2True), &fmus[i], "fmi2DoStep");
        clock_gettime(CLOCK_MONOTONIC, &t1);
        stepping += (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    }
    for (int i = 0; i < n_fmus; ++i) {
        fmus[i].terminate(fmus[i].c);
        fmus[i].free_instance(fmus[i].c);
        dlclose(fmus[i].library);
    }
    fprintf(stderr, "stepping: %.9f s for %ld steps\n", stepping, steps);
}

static void start(int i, char type, fmi2ValueReference vr, const char *value)
{
    Fmu *f = &fmus[i];
    if (type == 'R') {
        const fmi2Real x = strtod(value, NULL);
        check(f->set_real(f->c, &vr, 1, &x), f, "fmi2SetReal");
    } else if (type == 'I') {
        const fmi2Integer x = (fmi2Integer)strtol(value, NULL, 10);
        check(f->set_integer(f->c, &vr, 1, &x), f, "fmi2SetInteger");
    } else {
        const fmi2Boolean x = strcmp(value, "0") != 0 && strcmp(value, "false") != 0;
        check(f->set_boolean(f->c, &vr, 1, &x), f, "fmi2SetBoolean");
    }
}

static int fmu_index(int i)
{
    if (i < 0 || i >= n_fmus) fail("plan names an fmu that was not loaded", NULL);
    return i;
}

int main(int argc, char **argv)
{
    if (argc != 2) fail("usage: fmi2_host PLAN", NULL);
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
            start(fmu_index(i), type, u, b);
        } else if (sscanf(line, "connect %d %u %d %u", &i, &u, &j, &v) == 4) {
            if (n_links == MAX_LINKS) fail("too many connections", NULL);
            links[n_links++] = (Link){fmu_index(i), fmu_index(j), u, v};
        } else if (sscanf(line, "watch %d %u %95s", &i, &u, c) == 3) {
            if (n_watches == MAX_LINKS) fail("too many watched variables", NULL);
            snprintf(watch_names[n_watches], sizeof watch_names[0], "%s", c);
            watches[n_watches++] = (Link){fmu_index(i), 0, u, 0};
        } else if (sscanf(line, "run %lf %ld", &h, &steps) == 2) {
            run(h, steps);
        } else if (line[0] != '\n' && line[0] != '#') {
            fail("cannot read plan line", line);
        }
    }
    fclose(plan);
    return 0;
}
