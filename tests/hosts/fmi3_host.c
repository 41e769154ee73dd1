/*
 * The smallest FMI 3.0 co-simulation host: loads an unpacked FMU's Linux binary,
 * calls fmi3InstantiateCoSimulation with a logger that prints every message, and
 * reports whether an instance came back. With a step size and stop time it then
 * sets inputs, initializes at START_TIME, steps to the stop time and prints one
 * Float64 output. No Python in this process: the tests use it for the uuv-cosim
 * loader (it must start the recorded Python itself, or log why not and return NULL).
 *
 *   fmi3_host UNPACKED_FMU_DIR MODEL_IDENTIFIER TOKEN [START STEP STOP OUTPUT_VR [INPUT_VR=VALUE ...]]
 */
#include <dlfcn.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*logger_t)(void *env, int status, const char *category, const char *message);
typedef void *(*instantiate_t)(const char *, const char *, const char *, bool, bool, bool, bool,
                               const uint32_t[], size_t, void *, logger_t, void *);
typedef int (*instance_only_t)(void *);
typedef int (*enter_initialization_t)(void *, bool, double, double, bool, double);
typedef int (*float64_t)(void *, const uint32_t[], size_t, double[], size_t);
typedef int (*do_step_t)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef void (*free_t)(void *);

static void logger(void *env, int status, const char *category, const char *message) {
    (void)env;
    printf("log status=%d category=%s: %s\n", status, category, message);
}

static void *need(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        printf("missing %s\n", name);
        exit(1);
    }
    return f;
}

int main(int argc, char **argv) {
    char binary[4096], resources[4096];
    if (argc != 4 && argc < 8) {
        fprintf(stderr, "usage: %s DIR IDENTIFIER TOKEN [START STEP STOP OUTPUT_VR [VR=VALUE ...]]\n", argv[0]);
        return 2;
    }
    snprintf(binary, sizeof binary, "%s/binaries/x86_64-linux/%s.so", argv[1], argv[2]);
    snprintf(resources, sizeof resources, "%s/resources/", argv[1]); /* FMI 3.0: a path, not a URI */
    void *lib = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("dlopen failed: %s\n", dlerror());
        return 1;
    }
    instantiate_t instantiate = (instantiate_t)need(lib, "fmi3InstantiateCoSimulation");
    free_t free_instance = (free_t)need(lib, "fmi3FreeInstance");
    void *c = instantiate("probe", argv[3], resources, false, true, false, false, NULL, 0, NULL, logger, NULL);
    printf("instance: %s\n", c ? "created" : "NULL");
    if (!c || argc == 4) {
        if (c) free_instance(c);
        return 0;
    }

    double start = atof(argv[4]), step = atof(argv[5]), stop = atof(argv[6]), value = 0.0, last = 0.0;
    uint32_t output = (uint32_t)strtoul(argv[7], NULL, 10);
    float64_t set = (float64_t)need(lib, "fmi3SetFloat64"), get = (float64_t)need(lib, "fmi3GetFloat64");
    do_step_t do_step = (do_step_t)need(lib, "fmi3DoStep");
    bool event = false, terminate = false, early = false;
    int status = 0;
    for (int i = 8; i < argc; i++) {
        uint32_t vr;
        double v;
        if (sscanf(argv[i], "%u=%lf", &vr, &v) != 2) {
            fprintf(stderr, "not VR=VALUE: %s\n", argv[i]);
            return 2;
        }
        status |= set(c, &vr, 1, &v, 1);
    }
    status |= ((enter_initialization_t)need(lib, "fmi3EnterInitializationMode"))(c, false, 0.0, start, true, stop);
    status |= ((instance_only_t)need(lib, "fmi3ExitInitializationMode"))(c);
    long steps = (long)((stop - start) / step + 0.5);
    for (long n = 0; n < steps && status == 0; n++) /* t = start + n h, never accumulated */
        status |= do_step(c, start + n * step, step, true, &event, &terminate, &early, &last);
    status |= get(c, &output, 1, &value, 1);
    printf("status = %d\ntime = %.17g\nvalue = %.17g\n", status, last, value);
    ((instance_only_t)need(lib, "fmi3Terminate"))(c);
    free_instance(c);
    dlclose(lib); /* the whole life of an FMU: the tests run it under valgrind */
    return status != 0;
}
