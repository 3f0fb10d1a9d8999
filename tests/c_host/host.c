/*
 * A minimal FMI 2.0 co-simulation host in C, used by tests/test_c_host.py to
 * show that a flexfmu (pythonfmu) FMU runs outside a Python process.
 *
 *   host BINARY GUID RESOURCE_URI STEP N_STEPS OUT_VR [VR=VALUE ...]
 *
 * dlopens BINARY (binaries/linux64/<modelIdentifier>.so of an extracted FMU),
 * instantiates it with a logger callback, sets the Real VR=VALUE pairs after
 * fmi2SetupExperiment (before fmi2EnterInitializationMode), initialises, takes
 * N_STEPS steps of STEP seconds, and prints "t=<time> value=<OUT_VR>".
 * Exits non-zero with a message on any failing call.
 *
 * Per-call costs (docs/other-tools.md): with HOST_BENCH=N in the environment it
 * then times N more fmi2DoStep, fmi2SetReal (of the first VR=VALUE) and fmi2GetReal
 * calls each and prints "bench doStep_us=... setReal_us=... getReal_us=..."
 * (wall time per call). HOST_KEEP_TSTATE=1 first gives this thread a Python thread
 * state that it keeps (PyGILState_Ensure, then PyEval_SaveThread to release the
 * GIL, both looked up in the preloaded libpython), so that pythonfmu's
 * PyGILState_Ensure/Release in every call find one instead of creating and
 * destroying one.
 *
 * The host ends with _exit(): pythonfmu 0.7's binary writes into freed heap memory in
 * its teardown at process exit (src/flexfmu/cosim/pythonfmu_exit.py says why), and
 * glibc then may abort ("free(): corrupted unsorted chunks") in a later exit handler.
 * HOST_PLAIN_EXIT=1 returns from main instead, to show it.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef const char *fmi2String;
typedef int fmi2Boolean;
typedef double fmi2Real;
typedef unsigned int fmi2ValueReference;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                      fmi2Boolean, fmi2Real);
typedef fmi2Status (*ComponentOnly)(fmi2Component);
typedef void (*FreeInstance)(fmi2Component);
typedef fmi2Status (*RealAccess)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list ap;
    (void)env;
    fprintf(stderr, "[%s] %s (status %d): ", instance ? instance : "?",
            category ? category : "", (int)status);
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static void *sym(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "host: %s not found: %s\n", name, dlerror());
        exit(3);
    }
    return f;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* keep one Python thread state for this thread (see HOST_KEEP_TSTATE above) */
static int keep_thread_state(void)
{
    int (*ensure)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "PyGILState_Ensure");
    void *(*save)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    if (!ensure || !save) {
        fprintf(stderr, "host: no PyGILState_Ensure/PyEval_SaveThread in the process\n");
        return 0;
    }
    ensure();      /* a thread state for this thread, the GIL taken ... */
    save();        /* ... and released; the thread state stays */
    return 1;
}

#define CHECK(call, what)                                                \
    do {                                                                 \
        fmi2Status s_ = (call);                                          \
        if (s_ > fmi2Warning) {                                          \
            fprintf(stderr, "host: %s failed with status %d\n", what, (int)s_); \
            return 4;                                                    \
        }                                                                \
    } while (0)

int main(int argc, char **argv)
{
    if (argc < 7) {
        fprintf(stderr, "usage: %s BINARY GUID RESOURCE_URI STEP N_STEPS OUT_VR [VR=VALUE ...]\n",
                argv[0]);
        return 2;
    }
    const char *binary = argv[1], *guid = argv[2], *resources = argv[3];
    double h = atof(argv[4]);
    long n = atol(argv[5]);
    fmi2ValueReference out_vr = (fmi2ValueReference)strtoul(argv[6], NULL, 10);

    void *lib = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "host: dlopen failed: %s\n", dlerror());
        return 3;
    }
    Instantiate instantiate = (Instantiate)sym(lib, "fmi2Instantiate");
    SetupExperiment setup = (SetupExperiment)sym(lib, "fmi2SetupExperiment");
    ComponentOnly enter = (ComponentOnly)sym(lib, "fmi2EnterInitializationMode");
    ComponentOnly exit_ = (ComponentOnly)sym(lib, "fmi2ExitInitializationMode");
    ComponentOnly terminate = (ComponentOnly)sym(lib, "fmi2Terminate");
    FreeInstance free_instance = (FreeInstance)sym(lib, "fmi2FreeInstance");
    SetReal set_real = (SetReal)sym(lib, "fmi2SetReal");
    RealAccess get_real = (RealAccess)sym(lib, "fmi2GetReal");
    DoStep do_step = (DoStep)sym(lib, "fmi2DoStep");

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("c_host", fmi2CoSimulation, guid, resources, &cb, 0, 1);
    if (!c) {
        fprintf(stderr, "host: fmi2Instantiate returned NULL\n");
        return 4;
    }
    CHECK(setup(c, 0, 0.0, 0, 1, n * h), "fmi2SetupExperiment");
    for (int i = 7; i < argc; ++i) {
        char *eq = strchr(argv[i], '=');
        if (!eq) {
            fprintf(stderr, "host: %s is not VR=VALUE\n", argv[i]);
            return 2;
        }
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
        fmi2Real v = atof(eq + 1);
        CHECK(set_real(c, &vr, 1, &v), "fmi2SetReal");
    }
    CHECK(enter(c), "fmi2EnterInitializationMode");
    CHECK(exit_(c), "fmi2ExitInitializationMode");
    double t = 0.0;
    for (long k = 0; k < n; ++k) {
        CHECK(do_step(c, t, h, 1), "fmi2DoStep");
        t = (k + 1) * h;
    }
    fmi2Real value;
    CHECK(get_real(c, &out_vr, 1, &value), "fmi2GetReal");
    printf("t=%.9g value=%.17g\n", t, value);
    const char *bench = getenv("HOST_BENCH");
    if (bench && atol(bench) > 0) {
        long m = atol(bench);
        const char *keep = getenv("HOST_KEEP_TSTATE");
        if (keep && strcmp(keep, "1") == 0 && !keep_thread_state())
            return 5;
        fmi2ValueReference in_vr = argc > 7 ? (fmi2ValueReference)strtoul(argv[7], NULL, 10) : out_vr;
        fmi2Real in_v = argc > 7 ? atof(strchr(argv[7], '=') + 1) : 0.0;
        double t0 = now();
        for (long k = 0; k < m; ++k) {
            CHECK(do_step(c, t, h, 1), "fmi2DoStep");
            t += h;
        }
        double t1 = now();
        for (long k = 0; k < m; ++k)
            CHECK(set_real(c, &in_vr, 1, &in_v), "fmi2SetReal");
        double t2 = now();
        for (long k = 0; k < m; ++k)
            CHECK(get_real(c, &out_vr, 1, &value), "fmi2GetReal");
        double t3 = now();
        printf("bench doStep_us=%.3f setReal_us=%.3f getReal_us=%.3f\n", 1e6 * (t1 - t0) / m,
               1e6 * (t2 - t1) / m, 1e6 * (t3 - t2) / m);
    }
    CHECK(terminate(c), "fmi2Terminate");
    free_instance(c);
    dlclose(lib);
    if (getenv("HOST_PLAIN_EXIT"))
        return 0;
    fflush(stdout);
    fflush(stderr);
    _exit(0);            /* skip the FMU library's teardown at exit (see above) */
}
