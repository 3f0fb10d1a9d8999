/*
 * keep_tstate.so: one kept Python thread state per OS thread, for hosts that call
 * pythonfmu FMUs from threads Python did not create (libcosim's workers, a C host,
 * Simulink). Build and use (docs/other-tools.md):
 *
 *   gcc -O2 -shared -fPIC -o keep_tstate.so keep_tstate.c -ldl
 *   LD_PRELOAD="/path/to/keep_tstate.so /path/to/libpython3.11.so" host ...
 *
 * pythonfmu's binary wraps every FMI call in PyGILState_Ensure/PyGILState_Release.
 * On a thread without a Python thread state, Ensure creates one and the matching
 * Release destroys it again: a thread state allocated, registered and freed per
 * call. Preloaded, this library's PyGILState_Ensure interposes the one the FMU
 * binary calls: the first time a thread that has no thread state calls it (with the
 * interpreter running), it takes one extra Ensure that it never releases and lets
 * the GIL go again (PyEval_SaveThread), so that thread keeps its thread state and
 * every later Ensure/Release only takes and drops the GIL. Threads that already
 * have a thread state (Python's own) are passed straight through. The FMUs and
 * pythonfmu are not changed. A kept thread state is freed by the interpreter's
 * finalisation, not when its thread ends.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

typedef enum { PyGILState_LOCKED, PyGILState_UNLOCKED } PyGILState_STATE;

static PyGILState_STATE (*real_ensure)(void);
static void *(*this_thread_state)(void);
static void *(*save_thread)(void);
static int (*is_initialized)(void);
static __thread int kept;

static int resolve(void)
{
    if (!real_ensure) {
        this_thread_state = (void *(*)(void))dlsym(RTLD_NEXT, "PyGILState_GetThisThreadState");
        save_thread = (void *(*)(void))dlsym(RTLD_NEXT, "PyEval_SaveThread");
        is_initialized = (int (*)(void))dlsym(RTLD_NEXT, "Py_IsInitialized");
        real_ensure = (PyGILState_STATE(*)(void))dlsym(RTLD_NEXT, "PyGILState_Ensure");
    }
    return real_ensure && this_thread_state && save_thread && is_initialized;
}

PyGILState_STATE PyGILState_Ensure(void)
{
    if (!resolve()) {
        fputs("keep_tstate.so: no libpython after it in the process (preload it after "
              "keep_tstate.so)\n", stderr);
        abort();
    }
    if (!kept && is_initialized() && this_thread_state() == NULL) {
        real_ensure();                   /* a thread state for this thread, kept ... */
        save_thread();                   /* ... with the GIL released again */
        kept = 1;
    }
    return real_ensure();
}
