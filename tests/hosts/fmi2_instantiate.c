/*
 * The smallest FMI 2.0 host: loads an unpacked FMU's Linux binary, calls
 * fmi2Instantiate with a logger that prints every message, and reports whether
 * an instance came back. With STEPS it then initializes the instance at t = 0,
 * takes STEPS communication steps of 0.01 s, terminates and frees it, and
 * unloads the binary: the whole life of an FMU in a C host, which the tests run
 * under valgrind. No Python in this process; the tests use it for the loader's
 * failure cases too (no usable Python must mean a logged message and NULL, never
 * a crash).
 *
 *   fmi2_instantiate UNPACKED_FMU_DIR MODEL_IDENTIFIER GUID [STEPS]
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *(*instantiate_t)(const char *, int, const char *, const char *, const void *, int, int);
typedef int (*setup_experiment_t)(void *, int, double, double, int, double);
typedef int (*instance_only_t)(void *);
typedef int (*do_step_t)(void *, double, double, int);
typedef void (*free_t)(void *);

static const double STEP = 0.01; /* s: the step the FMUs are validated at */

static void logger(void *env, const char *instance, int status, const char *category, const char *message, ...) {
    va_list ap;
    (void)env;
    printf("log %s status=%d category=%s: ", instance, status, category);
    va_start(ap, message);
    vprintf(message, ap);
    va_end(ap);
    printf("\n");
}

struct callbacks {
    void *logger, *allocate, *free, *step_finished, *environment;
};

static void *look_up(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        printf("the binary does not export %s\n", name);
        exit(1);
    }
    return f;
}

/* Initialize at t = 0 and take `steps` steps; 0 when every call returned fmi2OK. */
static int run(void *lib, void *c, int steps) {
    setup_experiment_t setup = (setup_experiment_t)look_up(lib, "fmi2SetupExperiment");
    instance_only_t enter = (instance_only_t)look_up(lib, "fmi2EnterInitializationMode");
    instance_only_t leave = (instance_only_t)look_up(lib, "fmi2ExitInitializationMode");
    instance_only_t terminate = (instance_only_t)look_up(lib, "fmi2Terminate");
    do_step_t do_step = (do_step_t)look_up(lib, "fmi2DoStep");
    int status = setup(c, 0, 0.0, 0.0, 0, 0.0) | enter(c) | leave(c);
    for (int i = 0; i < steps && status == 0; i++) status = do_step(c, i * STEP, STEP, 1);
    status |= terminate(c);
    printf("steps: %d, status: %s\n", steps, status == 0 ? "OK" : "not OK");
    return status;
}

int main(int argc, char **argv) {
    char binary[4096], resources[4096];
    int steps = argc == 5 ? atoi(argv[4]) : -1, status = 0;
    if (argc != 4 && argc != 5) {
        fprintf(stderr, "usage: %s UNPACKED_FMU_DIR MODEL_IDENTIFIER GUID [STEPS]\n", argv[0]);
        return 2;
    }
    snprintf(binary, sizeof binary, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
    void *lib = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("dlopen failed: %s\n", dlerror());
        return 1;
    }
    instantiate_t instantiate = (instantiate_t)look_up(lib, "fmi2Instantiate");
    free_t free_instance = (free_t)look_up(lib, "fmi2FreeInstance");
    struct callbacks cb = {(void *)logger, (void *)calloc, (void *)free, NULL, NULL};
    void *c = instantiate("probe", 1 /* fmi2CoSimulation */, argv[3], resources, &cb, 0, 1);
    printf("instance: %s\n", c ? "created" : "NULL");
    if (c && steps >= 0) status = run(lib, c, steps);
    if (c) free_instance(c);
    if (steps >= 0) dlclose(lib);
    return status;
}
