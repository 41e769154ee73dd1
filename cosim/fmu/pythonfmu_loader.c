/*
 * Portable loader for a pythonfmu FMI 2.0 or pythonfmu3 FMI 3.0 co-simulation FMU (Linux).
 *
 * pythonfmu's binary (pythonfmu3's alike) leaves every Python symbol undefined:
 * it loads only into a process that already holds a libpython in its global
 * symbol scope. `uuv-cosim build` therefore renames that binary to
 * libpythonfmu-export.so and puts this loader in its place, under the FMU's
 * model identifier. The loader exports the FMI 2.0 co-simulation functions (or,
 * compiled with -DUUV_COSIM_FMI3, every FMI 3.0 function) and, at the first
 * fmi2Instantiate (fmi3InstantiateCoSimulation):
 *
 *   1. uses the host's Python when the process already has one running (fmpy,
 *      libcosimpy, a statically linked /usr/bin/python3): it never loads a second
 *      libpython; one in the process but not started (LD_PRELOAD) is started;
 *   2. otherwise loads the libpython named in resources/uuv_cosim_python.cfg
 *      (written at build time; overridden by UUV_COSIM_LIBPYTHON,
 *      UUV_COSIM_PYTHONHOME and UUV_COSIM_PYTHONPATH) with RTLD_GLOBAL, so that
 *      the standard library's extension modules resolve the interpreter's symbols,
 *      checks that its home holds a standard library, and starts it through
 *      Py_InitializeFromConfig, keeping the host's signal handlers (loader_python.h);
 *   3. checks that the FMU's own module (resources/slavemodule.txt, which imports
 *      the bundled model package and pythonfmu's bundled Python side) imports on
 *      the interpreter it started: the FMU needs a CPython 3 with its standard
 *      library and nothing else (no numpy); then loads pythonfmu's binary beside
 *      this file and forwards the FMI calls to it, but for FMI 2.0's getReal,
 *      setReal and doStep, which call the Python slave directly (loader_fast.h).
 *
 * Any failure is reported through the FMI logger and on stderr (some hosts, such
 * as ecos, show no FMU log and run on when instantiate fails), and the
 * instantiate function returns NULL: the host never crashes on a missing, broken
 * or partial Python. pythonfmu's binary is unloaded with the loader; an
 * interpreter the loader started stays until the process ends: finalizing
 * Python under FMUs that may still use it is unsafe (release_python_state).
 *
 * Built by `uuv-cosim build` with: cc -shared -fPIC -O2 -s -fvisibility=hidden -ldl -lpthread,
 * for FMI 3.0 with -DUUV_COSIM_FMI3 -I<the FMI 3.0 headers pythonfmu3 ships>: the standard's
 * prototypes then check every forwarded signature.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <libgen.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define EXPORT __attribute__((visibility("default")))

#ifndef UUV_COSIM_FMI3
/* FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h), spelled out so the
 * loader compiles without the standard's headers. */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef int fmi2Status; /* enum: fmi2OK = 0 ... fmi2Error = 3, fmi2Fatal = 4 */
typedef int fmi2Type;
typedef int fmi2StatusKind;
enum { fmi2Error = 3 };

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String instanceName, fmi2Status,
                                   fmi2String category, fmi2String message, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* Every function forwarded to pythonfmu as it is that returns fmi2Status:
 * X(name, parameters, arguments). */
#define FMI2_FORWARDED_FUNCTIONS(X)                                                                    \
    X(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]),    \
      (c, on, n, cat))                                                                              \
    X(fmi2SetupExperiment,                                                                          \
      (fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start, fmi2Boolean stopDefined, \
       fmi2Real stop),                                                                              \
      (c, tolDefined, tol, start, stopDefined, stop))                                               \
    X(fmi2EnterInitializationMode, (fmi2Component c), (c))                                          \
    X(fmi2ExitInitializationMode, (fmi2Component c), (c))                                           \
    X(fmi2Terminate, (fmi2Component c), (c))                                                        \
    X(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),  \
      (c, vr, n, v))                                                                                \
    X(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),  \
      (c, vr, n, v))                                                                                \
    X(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),    \
      (c, vr, n, v))                                                                                \
    X(fmi2SetInteger,                                                                               \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]), (c, vr, n, v)) \
    X(fmi2SetBoolean,                                                                               \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]), (c, vr, n, v)) \
    X(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]), \
      (c, vr, n, v))                                                                                \
    X(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))                                  \
    X(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s))                                   \
    X(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))                                 \
    X(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *size), (c, s, size))    \
    X(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size),         \
      (c, s, b, size))                                                                              \
    X(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s), \
      (c, b, size, s))                                                                              \
    X(fmi2GetDirectionalDerivative,                                                                 \
      (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, \
       const fmi2Real dz[], fmi2Real du[]),                                                         \
      (c, u, nu, z, nz, dz, du))                                                                    \
    X(fmi2SetRealInputDerivatives,                                                                  \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],         \
       const fmi2Real v[]),                                                                         \
      (c, vr, n, order, v))                                                                         \
    X(fmi2GetRealOutputDerivatives,                                                                 \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[], fmi2Real v[]), \
      (c, vr, n, order, v))                                                                         \
    X(fmi2CancelStep, (fmi2Component c), (c))                                                       \
    X(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (c, k, v))           \
    X(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v))   \
    X(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (c, k, v))   \
    X(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v))

/* The ones the loader answers itself when it can (loader_fast.h), else forwards. */
#define FMI2_DIRECT_FUNCTIONS(X)                                                                    \
    X(fmi2Reset, (fmi2Component c), (c))                                                            \
    X(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (c, vr, n, v)) \
    X(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),  \
      (c, vr, n, v))                                                                                \
    X(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior), (c, t, h, noSetPrior)) \
    X(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (c, k, v))
#define FMI2_STATUS_FUNCTIONS(X) FMI2_FORWARDED_FUNCTIONS(X) FMI2_DIRECT_FUNCTIONS(X)

#define DECLARE_POINTER(name, params, args) fmi2Status(*name) params;
static struct {
    fmi2Component (*fmi2Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    void (*fmi2FreeInstance)(fmi2Component);
    FMI2_STATUS_FUNCTIONS(DECLARE_POINTER)
} real;
#define STATUS_FUNCTIONS FMI2_STATUS_FUNCTIONS
#else /* FMI 3.0: the standard's headers, so the compiler checks each signature below */
#include "fmi3Functions.h"

/* A getter and a setter of one FMI 3.0 type T: X(name, parameters, arguments) twice. */
#define FMI3_GET_SET(X, T)                                                                          \
    X(fmi3Get##T, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3##T v[], size_t nv), \
      (c, vr, nvr, v, nv))                                                                          \
    X(fmi3Set##T, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3##T v[], size_t nv), \
      (c, vr, nvr, v, nv))
#define FMI3_INSTANCE_ONLY(X, name) X(name, (fmi3Instance c), (c))
#define VR_ARRAY fmi3Instance c, const fmi3ValueReference vr[], size_t nvr

/* Every forwarded function that returns fmi3Status, but fmi3EnterInitializationMode
 * (written out below): X(name, parameters, arguments). */
#define FMI3_STATUS_FUNCTIONS(X)                                                                    \
    X(fmi3SetDebugLogging, (fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]),     \
      (c, on, n, cat))                                                                              \
    FMI3_INSTANCE_ONLY(X, fmi3ExitInitializationMode)                                               \
    FMI3_INSTANCE_ONLY(X, fmi3EnterEventMode)                                                       \
    FMI3_INSTANCE_ONLY(X, fmi3Terminate)                                                            \
    FMI3_INSTANCE_ONLY(X, fmi3Reset)                                                                \
    FMI3_INSTANCE_ONLY(X, fmi3EnterConfigurationMode)                                               \
    FMI3_INSTANCE_ONLY(X, fmi3ExitConfigurationMode)                                                \
    FMI3_INSTANCE_ONLY(X, fmi3EvaluateDiscreteStates)                                               \
    FMI3_INSTANCE_ONLY(X, fmi3EnterContinuousTimeMode)                                              \
    FMI3_INSTANCE_ONLY(X, fmi3EnterStepMode)                                                        \
    FMI3_GET_SET(X, Float32) FMI3_GET_SET(X, Float64) FMI3_GET_SET(X, Int8) FMI3_GET_SET(X, UInt8)  \
    FMI3_GET_SET(X, Int16) FMI3_GET_SET(X, UInt16) FMI3_GET_SET(X, Int32) FMI3_GET_SET(X, UInt32)   \
    FMI3_GET_SET(X, Int64) FMI3_GET_SET(X, UInt64) FMI3_GET_SET(X, Boolean) FMI3_GET_SET(X, String) \
    X(fmi3GetBinary, (VR_ARRAY, size_t sizes[], fmi3Binary v[], size_t nv), (c, vr, nvr, sizes, v, nv)) \
    X(fmi3SetBinary, (VR_ARRAY, const size_t sizes[], const fmi3Binary v[], size_t nv),           \
      (c, vr, nvr, sizes, v, nv))                                                                   \
    X(fmi3GetClock, (VR_ARRAY, fmi3Clock v[]), (c, vr, nvr, v))                                     \
    X(fmi3SetClock, (VR_ARRAY, const fmi3Clock v[]), (c, vr, nvr, v))                               \
    X(fmi3GetNumberOfVariableDependencies, (fmi3Instance c, fmi3ValueReference vr, size_t *n), (c, vr, n)) \
    X(fmi3GetVariableDependencies,                                                                  \
      (fmi3Instance c, fmi3ValueReference dependent, size_t dependentIndices[],                     \
       fmi3ValueReference independents[], size_t independentIndices[], fmi3DependencyKind kinds[], size_t n), \
      (c, dependent, dependentIndices, independents, independentIndices, kinds, n))                 \
    X(fmi3GetFMUState, (fmi3Instance c, fmi3FMUState *s), (c, s))                                   \
    X(fmi3SetFMUState, (fmi3Instance c, fmi3FMUState s), (c, s))                                    \
    X(fmi3FreeFMUState, (fmi3Instance c, fmi3FMUState *s), (c, s))                                  \
    X(fmi3SerializedFMUStateSize, (fmi3Instance c, fmi3FMUState s, size_t *size), (c, s, size))     \
    X(fmi3SerializeFMUState, (fmi3Instance c, fmi3FMUState s, fmi3Byte b[], size_t size), (c, s, b, size)) \
    X(fmi3DeserializeFMUState, (fmi3Instance c, const fmi3Byte b[], size_t size, fmi3FMUState *s),  \
      (c, b, size, s))                                                                              \
    X(fmi3GetDirectionalDerivative,                                                                 \
      (fmi3Instance c, const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[], size_t nk, \
       const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[], size_t nsens),                      \
      (c, u, nu, k, nk, seed, ns, sens, nsens))                                                     \
    X(fmi3GetAdjointDerivative,                                                                     \
      (fmi3Instance c, const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[], size_t nk, \
       const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[], size_t nsens),                      \
      (c, u, nu, k, nk, seed, ns, sens, nsens))                                                     \
    X(fmi3GetIntervalDecimal, (VR_ARRAY, fmi3Float64 intervals[], fmi3IntervalQualifier q[]),       \
      (c, vr, nvr, intervals, q))                                                                   \
    X(fmi3GetIntervalFraction,                                                                      \
      (VR_ARRAY, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier q[]),       \
      (c, vr, nvr, counters, resolutions, q))                                                       \
    X(fmi3GetShiftDecimal, (VR_ARRAY, fmi3Float64 shifts[]), (c, vr, nvr, shifts))                  \
    X(fmi3GetShiftFraction, (VR_ARRAY, fmi3UInt64 counters[], fmi3UInt64 resolutions[]),          \
      (c, vr, nvr, counters, resolutions))                                                          \
    X(fmi3SetIntervalDecimal, (VR_ARRAY, const fmi3Float64 intervals[]), (c, vr, nvr, intervals))   \
    X(fmi3SetIntervalFraction, (VR_ARRAY, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), \
      (c, vr, nvr, counters, resolutions))                                                          \
    X(fmi3SetShiftDecimal, (VR_ARRAY, const fmi3Float64 shifts[]), (c, vr, nvr, shifts))            \
    X(fmi3SetShiftFraction, (VR_ARRAY, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), \
      (c, vr, nvr, counters, resolutions))                                                          \
    X(fmi3UpdateDiscreteStates,                                                                     \
      (fmi3Instance c, fmi3Boolean *update, fmi3Boolean *terminate, fmi3Boolean *nominalsChanged,   \
       fmi3Boolean *valuesChanged, fmi3Boolean *nextDefined, fmi3Float64 *next),                    \
      (c, update, terminate, nominalsChanged, valuesChanged, nextDefined, next))                    \
    X(fmi3CompletedIntegratorStep,                                                                  \
      (fmi3Instance c, fmi3Boolean noSetPrior, fmi3Boolean *enterEventMode, fmi3Boolean *terminate), \
      (c, noSetPrior, enterEventMode, terminate))                                                   \
    X(fmi3SetTime, (fmi3Instance c, fmi3Float64 t), (c, t))                                         \
    X(fmi3SetContinuousStates, (fmi3Instance c, const fmi3Float64 x[], size_t n), (c, x, n))        \
    X(fmi3GetContinuousStateDerivatives, (fmi3Instance c, fmi3Float64 dx[], size_t n), (c, dx, n))  \
    X(fmi3GetEventIndicators, (fmi3Instance c, fmi3Float64 z[], size_t n), (c, z, n))               \
    X(fmi3GetContinuousStates, (fmi3Instance c, fmi3Float64 x[], size_t n), (c, x, n))              \
    X(fmi3GetNominalsOfContinuousStates, (fmi3Instance c, fmi3Float64 nominals[], size_t n), (c, nominals, n)) \
    X(fmi3GetNumberOfEventIndicators, (fmi3Instance c, size_t *n), (c, n))                          \
    X(fmi3GetNumberOfContinuousStates, (fmi3Instance c, size_t *n), (c, n))                         \
    X(fmi3GetOutputDerivatives,                                                                     \
      (VR_ARRAY, const fmi3Int32 orders[], fmi3Float64 v[], size_t nv), (c, vr, nvr, orders, v, nv)) \
    X(fmi3DoStep,                                                                                   \
      (fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior, fmi3Boolean *eventNeeded, \
       fmi3Boolean *terminate, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime),          \
      (c, t, h, noSetPrior, eventNeeded, terminate, earlyReturn, lastSuccessfulTime))               \
    X(fmi3ActivateModelPartition, (fmi3Instance c, fmi3ValueReference clock, fmi3Float64 t), (c, clock, t))

#define DECLARE_POINTER(name, params, args) name##TYPE *name;
static struct {
    fmi3InstantiateCoSimulationTYPE *fmi3InstantiateCoSimulation;
    fmi3FreeInstanceTYPE *fmi3FreeInstance;
    fmi3EnterInitializationModeTYPE *fmi3EnterInitializationMode;
    FMI3_STATUS_FUNCTIONS(DECLARE_POINTER)
} real;
#define STATUS_FUNCTIONS FMI3_STATUS_FUNCTIONS
#endif

static pthread_mutex_t setup_lock = PTHREAD_MUTEX_INITIALIZER;
static int setup_done;          /* 1: tried (result in setup_error) */
static char setup_error[4096];  /* empty: the real binary is loaded and forwarded to */

static void fail(const char *format, ...) {
    va_list ap;
    va_start(ap, format);
    vsnprintf(setup_error, sizeof setup_error, format, ap);
    va_end(ap);
}

/* This file's folder: binaries/<platform>/ inside the unpacked FMU. */
static int own_folder(char *out, size_t size) {
    Dl_info info;
    char path[PATH_MAX];
    if (!dladdr((void *)&own_folder, &info) || !info.dli_fname) return 0;
    if (!realpath(info.dli_fname, path)) snprintf(path, sizeof path, "%s", info.dli_fname);
    snprintf(out, size, "%s", dirname(path));
    return 1;
}

#include "loader_python.h"
#ifndef UUV_COSIM_FMI3
#include "loader_fast.h"
#endif

/* pythonfmu's binary, released when this loader is unloaded, as the host would
 * release it without the loader (glibc keeps it mapped: see below). */
static void *real_library;
static void (*drop_python_state)(void); /* pythonfmu's finalizePythonInterpreter */

/* pythonfmu's binary drops its global shared_ptr<PyState> (finalizePythonInterpreter)
 * in an __attribute__((destructor)), which runs when the binary is unloaded. Being C++
 * with unique symbols, it is never unloaded before the process ends (dlclose leaves
 * it), so that destructor runs in exit's _dl_fini, after exit() has destroyed the
 * shared_ptr itself (a static object, destroyed through __cxa_atexit): it releases
 * the freed control block again (valgrind: invalid read in finalizePythonInterpreter;
 * now and then "free(): corrupted unsorted chunks", exit 134). The loader drops the
 * reference itself while it is alive, when it is unloaded or, for a host that exits
 * without unloading it, from an atexit handler registered after pythonfmu's binary
 * was loaded (so it runs before those static destructors): the late destructor then
 * finds it empty. Dropping it finalizes nothing: pythonfmu started no interpreter
 * here (this loader's, or the host's, ran first), and the loader's is never finalized
 * under objects other FMUs may still hold. Instances still alive keep their own
 * reference, and pythonfmu's binary stays loaded for a host's exit-time frees. */
static void release_python_state(void) {
    if (drop_python_state) drop_python_state();
    drop_python_state = NULL;
}

__attribute__((destructor)) static void unload_real_binary(void) {
    release_python_state();
    if (real_library) dlclose(real_library);
    real_library = NULL;
}

static int load_real_binary(const char *folder) {
    char path[PATH_MAX + 32];
    void *lib;
    snprintf(path, sizeof path, "%s/libpythonfmu-export.so", folder);
    if (!(lib = real_library = dlopen(path, RTLD_NOW | RTLD_LOCAL))) {
        fail("cannot load pythonfmu's binary '%s': %s", path, dlerror());
        return 0;
    }
#define LOOK_UP(name, params, args)                                             \
    if (!(*(void **)&real.name = dlsym(lib, #name))) {                          \
        fail("pythonfmu's binary '%s' does not export %s", path, #name);        \
        return 0;                                                               \
    }
#ifndef UUV_COSIM_FMI3
    LOOK_UP(fmi2Instantiate, , )
    LOOK_UP(fmi2FreeInstance, , )
#else
    LOOK_UP(fmi3InstantiateCoSimulation, , )
    LOOK_UP(fmi3FreeInstance, , )
    LOOK_UP(fmi3EnterInitializationMode, , )
#endif
    STATUS_FUNCTIONS(LOOK_UP)
    *(void **)&drop_python_state = dlsym(lib, "finalizePythonInterpreter");
    if (drop_python_state && atexit(release_python_state) != 0) drop_python_state = NULL;
    return 1;
}

static void set_up(void) {
    char folder[PATH_MAX], relative[PATH_MAX + 32], resources[PATH_MAX + 32];
    if (!own_folder(folder, sizeof folder)) {
        fail("cannot locate the loader's own file (dladdr)");
        return;
    }
    snprintf(relative, sizeof relative, "%s/../../resources", folder);
    if (!realpath(relative, resources)) snprintf(resources, sizeof resources, "%s", relative);
    if (start_python(resources) && load_real_binary(folder)) {
#ifndef UUV_COSIM_FMI3
        set_up_fast_path(resources);
#endif
    }
}

/* Set up once, on the first instantiate; the error, or "" once the real binary is loaded. */
static const char *set_up_once(void) {
    pthread_mutex_lock(&setup_lock);
    if (!setup_done) {
        set_up();
        setup_done = 1;
    }
    pthread_mutex_unlock(&setup_lock);
    return setup_error;
}

#ifndef UUV_COSIM_FMI3
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *callbacks, fmi2Boolean visible,
                                     fmi2Boolean loggingOn) {
    if (*set_up_once()) {
        /* the logger's message is a printf format: pass the text with every % doubled */
        char message[2 * sizeof setup_error + 32] = "uuv-cosim loader: ";
        size_t n = strlen(message);
        for (const char *p = setup_error; *p && n + 2 < sizeof message; p++) {
            if (*p == '%') message[n++] = '%';
            message[n++] = *p;
        }
        message[n] = '\0';
        if (callbacks && callbacks->logger)
            callbacks->logger(callbacks->componentEnvironment, name, fmi2Error, "logStatusError", message);
        fprintf(stderr, "%s: uuv-cosim loader: %s\n", name ? name : "FMU", setup_error);
        return NULL;
    }
    instance *x = calloc(1, sizeof *x);
    if (!x) return NULL;
    if (!(x->real = real.fmi2Instantiate(name, type, guid, resources, callbacks, visible, loggingOn))) {
        free(x);
        return NULL;
    }
    if (callbacks) x->logger = callbacks->logger, x->environment = callbacks->componentEnvironment;
    snprintf(x->name, sizeof x->name, "%s", name ? name : "");
    take_slave(x);
    return x;
}

/* Until an instance exists the host has no component to pass: these guards only
 * keep a host that calls out of order from jumping through a NULL pointer. */
EXPORT void fmi2FreeInstance(fmi2Component c) {
    instance *x = c;
    if (!real.fmi2FreeInstance || !x) return;
    if (x->slave) {
        int gil = fast.ensure();
        drop_slave(x);
        fast.release(gil);
    }
    real.fmi2FreeInstance(x->real);
    free(x);
}

/* The host's handle is the loader's instance: pythonfmu gets its own. */
#define FORWARD(name, params, args)                            \
    EXPORT fmi2Status name params {                            \
        if (!real.name || !c) return fmi2Error;                \
        c = ((instance *)c)->real;                             \
        return real.name args;                                 \
    }
FMI2_FORWARDED_FUNCTIONS(FORWARD)

#define INSTANCE_OR_ERROR(name)                                \
    instance *x = c;                                           \
    if (!real.name || !x) return fmi2Error;                    \
    if (x->fatal) return fmi2Fatal;

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    INSTANCE_OR_ERROR(fmi2GetReal)
    return x->slave ? direct_get_real(x, vr, n, v) : real.fmi2GetReal(x->real, vr, n, v);
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    INSTANCE_OR_ERROR(fmi2SetReal)
    return x->slave ? direct_set_real(x, vr, n, v) : real.fmi2SetReal(x->real, vr, n, v);
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    INSTANCE_OR_ERROR(fmi2DoStep)
    return x->slave ? direct_do_step(x, t, h) : real.fmi2DoStep(x->real, t, h, noSetPrior);
}

/* pythonfmu's record of the last completed step misses the direct steps: the loader's. */
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    INSTANCE_OR_ERROR(fmi2GetRealStatus)
    if (x->slave && k == fmi2LastSuccessfulTime && v) {
        *v = x->last_successful_time;
        return fmi2OK;
    }
    return real.fmi2GetRealStatus(x->real, k, v);
}

/* pythonfmu's reset makes a new Python slave: the direct calls go to that one. */
EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    INSTANCE_OR_ERROR(fmi2Reset)
    fmi2Status status = real.fmi2Reset(x->real);
    if (x->slave) take_slave(x);
    x->last_successful_time = 0.0;
    return status;
}
#else /* FMI 3.0 */

EXPORT const char *fmi3GetVersion(void) { return fmi3Version; }

/* The FMI 3.0 logger takes a plain message (not a printf format). */
static void report(fmi3InstanceEnvironment environment, fmi3LogMessageCallback log, fmi3String name,
                   const char *text) {
    char message[sizeof setup_error + 32];
    snprintf(message, sizeof message, "uuv-cosim loader: %s", text);
    if (log) log(environment, fmi3Error, "logStatusError", message);
    fprintf(stderr, "%s: %s\n", name ? name : "FMU", message);
}

EXPORT fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                                fmi3Boolean visible, fmi3Boolean loggingOn,
                                                fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                                const fmi3ValueReference required[], size_t nRequired,
                                                fmi3InstanceEnvironment environment,
                                                fmi3LogMessageCallback log,
                                                fmi3IntermediateUpdateCallback intermediateUpdate) {
    if (*set_up_once()) {
        report(environment, log, name, setup_error);
        return NULL;
    }
    return real.fmi3InstantiateCoSimulation(name, token, resources, visible, loggingOn, eventModeUsed,
                                            earlyReturnAllowed, required, nRequired, environment, log,
                                            intermediateUpdate);
}

/* The FMUs declare co-simulation only: refuse the other interface types with a message
 * (pythonfmu3 would throw a C++ exception through its C interface, ending the host). */
EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                                 fmi3Boolean visible, fmi3Boolean loggingOn,
                                                 fmi3InstanceEnvironment environment, fmi3LogMessageCallback log) {
    report(environment, log, name, "this FMU implements co-simulation only (no model exchange)");
    return NULL;
}

EXPORT fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                                      fmi3Boolean visible, fmi3Boolean loggingOn,
                                                      fmi3InstanceEnvironment environment,
                                                      fmi3LogMessageCallback log, fmi3ClockUpdateCallback clock,
                                                      fmi3LockPreemptionCallback lock,
                                                      fmi3UnlockPreemptionCallback unlock) {
    report(environment, log, name, "this FMU implements co-simulation only (no scheduled execution)");
    return NULL;
}

EXPORT void fmi3FreeInstance(fmi3Instance c) {
    if (real.fmi3FreeInstance && c) real.fmi3FreeInstance(c);
}

/* pythonfmu3 0.3.4 drops startTime here; its fmi3SetTime hands a time to the Python
 * slave (set_time), which for our co-simulation FMUs records it as the start time. */
EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                              fmi3Float64 startTime, fmi3Boolean stopTimeDefined,
                                              fmi3Float64 stopTime) {
    fmi3Status status;
    if (!real.fmi3EnterInitializationMode) return fmi3Error;
    if ((status = real.fmi3SetTime(c, startTime)) > fmi3Warning) return status;
    return real.fmi3EnterInitializationMode(c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime);
}

#define FORWARD(name, params, args) \
    EXPORT fmi3Status name params { return real.name ? real.name args : fmi3Error; }
FMI3_STATUS_FUNCTIONS(FORWARD)
#endif
