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
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
    CHECK(terminate(c), "fmi2Terminate");
    free_instance(c);
    dlclose(lib);
    return 0;
}
