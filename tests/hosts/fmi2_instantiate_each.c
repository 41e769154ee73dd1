/*
 * Several FMUs in one process, no Python of its own: loads each unpacked FMU's
 * Linux binary in turn, calls fmi2Instantiate with a logger that prints every
 * message, and says whether an instance came back. The tests use it for what one
 * FMU's loader leaves to the next (a failed start of Python must not be retried
 * on a half-made interpreter).
 *
 *   fmi2_instantiate_each DIR IDENTIFIER GUID [DIR IDENTIFIER GUID ...]
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *(*instantiate_t)(const char *, int, const char *, const char *, const void *, int, int);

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

int main(int argc, char **argv) {
    if (argc < 4 || (argc - 1) % 3 != 0) {
        fprintf(stderr, "usage: %s DIR IDENTIFIER GUID [DIR IDENTIFIER GUID ...]\n", argv[0]);
        return 2;
    }
    for (int i = 1; i + 2 < argc; i += 3) {
        char binary[4096], resources[4096];
        snprintf(binary, sizeof binary, "%s/binaries/linux64/%s.so", argv[i], argv[i + 1]);
        snprintf(resources, sizeof resources, "file://%s/resources", argv[i]);
        void *lib = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
        instantiate_t instantiate = lib ? (instantiate_t)dlsym(lib, "fmi2Instantiate") : NULL;
        if (!instantiate) {
            printf("%s: cannot load: %s\n", argv[i + 1], dlerror());
            return 1;
        }
        struct callbacks cb = {(void *)logger, (void *)calloc, (void *)free, NULL, NULL};
        void *c = instantiate(argv[i + 1], 1 /* fmi2CoSimulation */, argv[i + 2], resources, &cb, 0, 1);
        printf("%s: %s\n", argv[i + 1], c ? "created" : "NULL");
        fflush(stdout);
    }
    return 0;
}
