/*
 * The uuv-cosim loader's Python start (included once, by pythonfmu_loader.c, which
 * defines fail()). start_python() leaves the process with a running interpreter
 * whose GIL is released, or returns 0 after fail(): it never ends the host.
 *
 * Which interpreter:
 *   - the process's own, when it has one running (fmpy, libcosimpy, our master);
 *   - a libpython already in the process's global scope but not started (a host run
 *     with LD_PRELOAD=<libpython>, pythonfmu's documented workaround, or a C program
 *     linked with libpython): that one is started. Loading the recorded one beside it
 *     would put two libpythons in the process, and pythonfmu's binary and every
 *     extension module would bind to whichever the global scope lists first. It gets
 *     the recorded home and pythonpath only when it is the recorded file;
 *   - otherwise the recorded one (resources/uuv_cosim_python.cfg, or the environment).
 *
 * The start goes through Py_InitializeFromConfig, whose PyStatus reports a failure
 * (Py_InitializeEx ends the process on one), after a check that the home really
 * holds a standard library; then the FMU's own module must import on it
 * (check_fmu_imports). An interpreter the loader starts is never finalized:
 * see release_python_state() in pythonfmu_loader.c.
 */
#include <elf.h>
#include <signal.h>
#include <sys/stat.h>

/* The Python to load: key = value lines of resources/uuv_cosim_python.cfg, then the
 * environment. UUV_COSIM_LIBPYTHON names another Python, so it also drops the
 * file's home and pythonpath (they belong to the Python it replaces). */
struct runtime {
    char libpython[PATH_MAX], home[PATH_MAX], pythonpath[8192], preload[8192];
    int bundled; /* the FMU's own CPython (runtime = bundled): started isolated, loader_bundled.c */
};

/* A value of the file: a relative path names a file inside the FMU's resources folder. */
static void config_path(char *out, size_t size, const char *resources, const char *value) {
    if (*value && *value != '/') snprintf(out, size, "%s/%s", resources, value);
    else snprintf(out, size, "%s", value);
}

/* The space-separated relative paths of `value`, each made absolute, ':'-joined. */
static void config_paths(char *out, size_t size, const char *resources, const char *value) {
    char copy[8192], *save = NULL, path[PATH_MAX + 64];
    size_t used = 0;
    out[0] = '\0';
    snprintf(copy, sizeof copy, "%s", value);
    for (char *item = strtok_r(copy, " :", &save); item && used < size; item = strtok_r(NULL, " :", &save)) {
        config_path(path, sizeof path, resources, item);
        used += (size_t)snprintf(out + used, size - used, "%s%s", used ? ":" : "", path);
    }
}

static void read_config(const char *file, struct runtime *rt) {
    FILE *f = fopen(file, "r");
    char line[8192], resources[PATH_MAX];
    if (!f) return;
    snprintf(resources, sizeof resources, "%s", file);
    *strrchr(resources, '/') = '\0'; /* the file is <resources>/uuv_cosim_python.cfg */
    while (fgets(line, sizeof line, f)) {
        char *key = line, *eq = strchr(line, '='), *value, *end;
        if (line[0] == '#' || !eq) continue;
        *eq = '\0';
        value = eq + 1;
        for (end = eq; end > key && (end[-1] == ' ' || end[-1] == '\t'); *--end = '\0') {}
        while (*value == ' ' || *value == '\t') value++;
        value[strcspn(value, "\r\n")] = '\0';
        if (!strcmp(key, "libpython")) config_path(rt->libpython, sizeof rt->libpython, resources, value);
        else if (!strcmp(key, "home")) config_path(rt->home, sizeof rt->home, resources, value);
        else if (!strcmp(key, "pythonpath")) config_paths(rt->pythonpath, sizeof rt->pythonpath, resources, value);
        else if (!strcmp(key, "preload")) config_paths(rt->preload, sizeof rt->preload, resources, value);
        else if (!strcmp(key, "runtime")) rt->bundled = !strcmp(value, "bundled");
    }
    fclose(f);
}

static void choose_runtime(const char *config, struct runtime *rt) {
    const char *lib = getenv("UUV_COSIM_LIBPYTHON"), *home = getenv("UUV_COSIM_PYTHONHOME"),
               *path = getenv("UUV_COSIM_PYTHONPATH");
    memset(rt, 0, sizeof *rt);
    if (lib && *lib) snprintf(rt->libpython, sizeof rt->libpython, "%s", lib);
    else read_config(config, rt);
    if (rt->bundled) return; /* the FMU's own Python takes nothing from the environment */
    if (home) snprintf(rt->home, sizeof rt->home, "%s", home);
    if (path) snprintf(rt->pythonpath, sizeof rt->pythonpath, "%s", path);
}

static int same_file(const char *a, const char *b) {
    char real_a[PATH_MAX], real_b[PATH_MAX];
    return realpath(a, real_a) && realpath(b, real_b) && !strcmp(real_a, real_b);
}

/* The libpython already in the global scope (see the header): from here on the
 * runtime names it, with the recorded home and pythonpath only if it is the
 * recorded file (the environment's still apply). */
static void adopt_loaded_libpython(void *is_initialized, struct runtime *rt) {
    Dl_info info;
    memset(&info, 0, sizeof info);
    if (!dladdr(is_initialized, &info) || !info.dli_fname) return;
    if (*rt->libpython && same_file(info.dli_fname, rt->libpython)) return;
    snprintf(rt->libpython, sizeof rt->libpython, "%s", info.dli_fname);
    rt->bundled = 0; /* another Python: started as the machine's own, below */
    if (!getenv("UUV_COSIM_PYTHONHOME")) rt->home[0] = '\0';
    if (!getenv("UUV_COSIM_PYTHONPATH")) rt->pythonpath[0] = '\0';
}

/* dlopen maps a shared library's segments as its header describes them: a truncated file
 * (a partial copy, a full disk) then ends the host with SIGBUS at the first touch of a
 * page past its end. Whether it is there and every segment lies within the file; 1, or 0
 * after fail(). */
static int whole_shared_library(const char *path) {
    Elf64_Ehdr header;
    Elf64_Phdr segment;
    struct stat st;
    FILE *f = fopen(path, "rb");
    int whole = f && fstat(fileno(f), &st) == 0 && fread(&header, sizeof header, 1, f) == 1 &&
                !memcmp(header.e_ident, ELFMAG, SELFMAG) && header.e_ident[EI_CLASS] == ELFCLASS64 &&
                header.e_phentsize == sizeof segment &&
                header.e_phoff + (Elf64_Off)header.e_phnum * sizeof segment <= (Elf64_Off)st.st_size;
    for (int i = 0; whole && i < header.e_phnum; i++) {
        whole = fseek(f, (long)(header.e_phoff + (Elf64_Off)i * sizeof segment), SEEK_SET) == 0 &&
                fread(&segment, sizeof segment, 1, f) == 1 &&
                (segment.p_type != PT_LOAD || segment.p_offset + segment.p_filesz <= (Elf64_Off)st.st_size);
    }
    if (f) fclose(f);
    if (!f) fail("the FMU's Python runtime is incomplete: %s is missing (rebuild the FMU)", path);
    else if (!whole) fail("the FMU's Python runtime is damaged: '%s' is not a whole 64-bit shared library "
                          "(truncated? copy or rebuild the FMU)", path);
    return whole;
}

/* The libraries the FMU's own Python's extension modules need beyond glibc (zlib, ...),
 * loaded into the global scope first, so that each module's DT_NEEDED finds them by
 * name. 1, or 0 after fail(). */
static int preload_libraries(const struct runtime *rt) {
    char list[sizeof rt->preload], *save = NULL;
    snprintf(list, sizeof list, "%s", rt->preload);
    for (char *path = strtok_r(list, ":", &save); path; path = strtok_r(NULL, ":", &save)) {
        if (!whole_shared_library(path)) return 0;
        if (!dlopen(path, RTLD_NOW | RTLD_GLOBAL)) {
            fail("the FMU's Python runtime is incomplete: cannot load '%s': %s (rebuild the FMU)", path, dlerror());
            return 0;
        }
    }
    return 1;
}

/* The handle of the libpython to start in *py (RTLD_DEFAULT, which is NULL: the one
 * in the global scope); 1, or 0 after fail(). */
static int open_libpython(const char *config, struct runtime *rt, void **py) {
    void *is_initialized = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    choose_runtime(config, rt);
    *py = RTLD_DEFAULT;
    if (is_initialized) {
        adopt_loaded_libpython(is_initialized, rt);
        return 1;
    }
    if (!*rt->libpython) {
        fail("no Python to run on: %s names no libpython and UUV_COSIM_LIBPYTHON is not set "
             "(set it to the libpython3.x.so of a CPython 3 with its standard library)", config);
        return 0;
    }
    if (rt->bundled && (!preload_libraries(rt) || !whole_shared_library(rt->libpython))) return 0;
    if (!(*py = dlopen(rt->libpython, RTLD_NOW | RTLD_GLOBAL))) {
        fail("cannot load libpython '%s' (from %s): %s; point UUV_COSIM_LIBPYTHON at the "
             "libpython3.x.so of a CPython 3 with its standard library",
             rt->libpython, getenv("UUV_COSIM_LIBPYTHON") ? "UUV_COSIM_LIBPYTHON" : config, dlerror());
        return 0;
    }
    if (!dlsym(*py, "Py_IsInitialized")) {
        fail("'%s' is not a libpython (no Py_IsInitialized)", rt->libpython);
        return 0;
    }
    return 1;
}

/* A wrong or partial home makes CPython fail deep in its start (or, through
 * Py_InitializeEx, end the process): check first that it holds a standard library,
 * as a folder (os.py, the encodings package, the extension modules' lib-dynload) or
 * as CPython's zip (lib/pythonXY.zip). The version comes from the library itself. */
static int check_home(void *py, const struct runtime *rt) {
    const char *(*get_version)(void) = (const char *(*)(void))dlsym(py, "Py_GetVersion");
    static const char *const landmarks[] = {"os.py", "encodings/__init__.py", "lib-dynload"};
    char path[PATH_MAX + 64];
    int major = 0, minor = 0;
    if (!*rt->home) return 1; /* no home given: CPython finds its own, and reports failure below */
    if (!get_version || sscanf(get_version(), "%d.%d", &major, &minor) != 2) {
        fail("'%s' does not say its version (Py_GetVersion)", rt->libpython);
        return 0;
    }
    snprintf(path, sizeof path, "%s/lib/python%d%d.zip", rt->home, major, minor);
    if (access(path, R_OK) == 0) return 1;
    for (size_t i = 0; i < sizeof landmarks / sizeof *landmarks; i++) {
        snprintf(path, sizeof path, "%s/lib/python%d.%d/%s", rt->home, major, minor, landmarks[i]);
        if (access(path, R_OK) != 0) {
            fail("Python home '%s' holds no standard library for %s (Python %d.%d; %s is missing); "
                 "set UUV_COSIM_PYTHONHOME to that Python's sys.base_prefix",
                 rt->home, rt->libpython, major, minor, path);
            return 0;
        }
    }
    return 1;
}

/* Set an environment variable while CPython reads its configuration only. */
struct saved_env { const char *name; char *old; int had; };

static void push_env(struct saved_env *s, const char *name, const char *value, int prepend) {
    const char *old = getenv(name);
    s->name = name;
    s->had = old != NULL;
    s->old = old ? strdup(old) : NULL;
    if (!value || !*value) return;
    if (prepend && old && *old) {
        size_t n = strlen(value) + strlen(old) + 2;
        char *joined = malloc(n);
        if (!joined) return;
        snprintf(joined, n, "%s:%s", value, old);
        setenv(name, joined, 1);
        free(joined);
    } else if (!old) {
        setenv(name, value, 1);
    }
}

static void pop_env(struct saved_env *s) {
    if (s->had) setenv(s->name, s->old, 1);
    else unsetenv(s->name);
    free(s->old);
}

/* CPython's PyStatus (Include/cpython/initconfig.h, the same layout since 3.8). */
typedef struct { int type; const char *func, *err_msg; int exitcode; } PyStatus;
/* PyConfig's layout changes with the version: CPython fills it, the loader only holds
 * the memory (larger than any version's PyConfig) and hands it back. */
static union { char bytes[16384]; long double align; } py_config;

/* The signals CPython's start takes over (SIGINT's handler, SIGPIPE and SIGXFSZ
 * ignored): the host keeps its own, as Py_InitializeEx(0) would leave them. */
static const int host_signals[] = {SIGINT, SIGPIPE, SIGXFSZ};
#define N_HOST_SIGNALS (sizeof host_signals / sizeof *host_signals)

static void save_host_signals(struct sigaction saved[N_HOST_SIGNALS]) {
    memset(saved, 0, N_HOST_SIGNALS * sizeof *saved);
    for (size_t i = 0; i < N_HOST_SIGNALS; i++) sigaction(host_signals[i], NULL, &saved[i]);
}

static void restore_host_signals(const struct sigaction saved[N_HOST_SIGNALS]) {
    for (size_t i = 0; i < N_HOST_SIGNALS; i++) sigaction(host_signals[i], &saved[i], NULL);
}

/* Start the interpreter of py; 1, or 0 after fail(). */
static int initialize(void *py, const struct runtime *rt) {
    void (*init_config)(void *) = (void (*)(void *))dlsym(py, "PyConfig_InitPythonConfig");
    PyStatus (*start)(const void *) = (PyStatus(*)(const void *))dlsym(py, "Py_InitializeFromConfig");
    void (*clear_config)(void *) = (void (*)(void *))dlsym(py, "PyConfig_Clear");
    struct sigaction saved[N_HOST_SIGNALS];
    struct saved_env home, path;
    PyStatus status;

    if (!init_config || !start || !clear_config) {
        fail("'%s' lacks Py_InitializeFromConfig (a CPython before 3.8?)", rt->libpython);
        return 0;
    }
    memset(&status, 0, sizeof status);
    save_host_signals(saved);
    push_env(&home, "PYTHONHOME", rt->home, 0);
    push_env(&path, "PYTHONPATH", rt->pythonpath, 1);
    init_config(&py_config); /* reads PYTHONHOME and PYTHONPATH, set just above */
    status = start(&py_config);
    clear_config(&py_config);
    pop_env(&path);
    pop_env(&home);
    restore_host_signals(saved);
    if (status.type != 0) {
        fail("the Python of '%s' did not start (home '%s', pythonpath '%s'): %s%s%s", rt->libpython,
             rt->home, rt->pythonpath, status.func ? status.func : "", status.func ? ": " : "",
             status.err_msg ? status.err_msg : "exit requested");
        return 0;
    }
    return 1;
}

#ifndef UUV_COSIM_NO_BUNDLED_PYTHON
int start_bundled_python(void *py, const char *home, const char *const paths[], size_t n_paths, char *error,
                         size_t size); /* loader_bundled.c */
#else /* built where the Python headers were missing: such a build writes no FMU that carries a Python */
static int start_bundled_python(void *py, const char *home, const char *const paths[], size_t n_paths,
                                char *error, size_t size) {
    (void)py, (void)home, (void)paths, (void)n_paths;
    snprintf(error, size, "this loader was built without the Python headers it needs to start it");
    return 0;
}
#endif

/* Start the FMU's own Python (rt->bundled): its home and every search-path entry must be
 * there, then loader_bundled.c starts it isolated. 1, or 0 after fail(). */
static int start_bundled(void *py, const struct runtime *rt) {
    char list[sizeof rt->pythonpath], *save = NULL, why[1024] = "";
    const char *paths[16];
    size_t n = 0;
    struct sigaction saved[N_HOST_SIGNALS];
    int started;
    snprintf(list, sizeof list, "%s", rt->pythonpath);
    for (char *path = strtok_r(list, ":", &save); path && n < 16; path = strtok_r(NULL, ":", &save))
        paths[n++] = path;
    for (size_t i = 0; i < n; i++) {
        if (access(paths[i], R_OK) != 0) {
            fail("the FMU's Python runtime is incomplete: %s is missing (rebuild the FMU)", paths[i]);
            return 0;
        }
    }
    save_host_signals(saved);
    started = start_bundled_python(py, rt->home, paths, n, why, sizeof why);
    restore_host_signals(saved);
    if (!started) fail("the FMU's own Python ('%s', home '%s') did not start: %s", rt->libpython, rt->home, why);
    return started;
}

typedef void *PyObj;

/* The module pythonfmu imports first: the first line of resources/slavemodule.txt
 * (pythonfmu's own record of it); 1, or 0 after fail(). */
static int read_entry_module(const char *resources, char *name, size_t size) {
    char file[PATH_MAX + 32];
    FILE *f;
    snprintf(file, sizeof file, "%s/slavemodule.txt", resources);
    name[0] = '\0';
    if ((f = fopen(file, "r"))) {
        if (!fgets(name, (int)size, f)) name[0] = '\0';
        fclose(f);
    }
    name[strcspn(name, "\r\n")] = '\0';
    if (!*name) fail("the FMU names no Python module to run: %s is missing or empty", file);
    return *name != '\0';
}

/* The Python C API functions the import check calls (resolved from py). */
struct python_api {
    PyObj (*import)(const char *), (*get_attr)(PyObj, const char *), (*from_utf8)(const char *),
        (*to_str)(PyObj);
    int (*list_insert)(PyObj, long, PyObj);
    void (*fetch)(PyObj *, PyObj *, PyObj *), (*decref)(PyObj);
    const char *(*utf8)(PyObj);
};

static int resolve_api(void *py, const struct runtime *rt, struct python_api *api) {
    memset(api, 0, sizeof *api);
    *(void **)&api->import = dlsym(py, "PyImport_ImportModule");
    *(void **)&api->get_attr = dlsym(py, "PyObject_GetAttrString");
    *(void **)&api->from_utf8 = dlsym(py, "PyUnicode_FromString");
    *(void **)&api->to_str = dlsym(py, "PyObject_Str");
    *(void **)&api->list_insert = dlsym(py, "PyList_Insert");
    *(void **)&api->fetch = dlsym(py, "PyErr_Fetch");
    *(void **)&api->decref = dlsym(py, "Py_DecRef");
    *(void **)&api->utf8 = dlsym(py, "PyUnicode_AsUTF8");
    if (api->import && api->get_attr && api->from_utf8 && api->to_str && api->list_insert && api->fetch &&
        api->decref && api->utf8)
        return 1;
    fail("'%s' lacks the Python C API functions this loader needs", rt->libpython);
    return 0;
}

/* Put the FMU's resources folder first on sys.path, as pythonfmu does before its own
 * import (a second entry for the same folder is harmless); 1 on success. */
static int put_resources_on_path(const struct python_api *api, const char *resources) {
    PyObj sys = api->import("sys"), path = sys ? api->get_attr(sys, "path") : NULL,
          folder = path ? api->from_utf8(resources) : NULL;
    int done = folder && api->list_insert(path, 0, folder) == 0;
    if (folder) api->decref(folder);
    if (path) api->decref(path);
    if (sys) api->decref(sys);
    return done;
}

/* What the FMU needs beyond the standard library (which check_home and CPython's start
 * have checked): its own bundled package, and pythonfmu's Python side bundled beside it,
 * import. The entry module is imported here, as pythonfmu would import it, so a missing
 * module (say an FMU built with a package the importing machine lacks) is said here,
 * with the module and the reason; pythonfmu then finds it in sys.modules. 1, or 0
 * after fail(). The GIL is held. */
static int check_fmu_imports(void *py, const struct runtime *rt, const char *resources) {
    struct python_api api;
    char entry[256];
    PyObj module, type = NULL, value = NULL, traceback = NULL, text = NULL;
    const char *why = NULL;

    if (!resolve_api(py, rt, &api) || !read_entry_module(resources, entry, sizeof entry)) return 0;
    if (put_resources_on_path(&api, resources) && (module = api.import(entry))) {
        api.decref(module);
        return 1;
    }
    api.fetch(&type, &value, &traceback);
    if (value && (text = api.to_str(value))) why = api.utf8(text);
    fail("the Python of '%s' cannot import the FMU's module %s from %s (%s; home '%s', pythonpath '%s'): "
         "the FMU's resources are incomplete, or its code needs more than a CPython 3 with its standard library",
         rt->libpython, entry, resources, why ? why : "unknown error", rt->home, rt->pythonpath);
    if (text) api.decref(text);
    if (type) api.decref(type);
    if (value) api.decref(value);
    if (traceback) api.decref(traceback);
    return 0;
}

/* Start (or find) the interpreter for the FMU whose resources folder is given. */
static int start_python(const char *resources) {
    static struct runtime rt; /* static: 12 kB off the host's (possibly small) thread stack */
    char config[PATH_MAX + 64];
    void *py = RTLD_DEFAULT, *(*save_thread)(void);
    int (*is_initialized)(void), (*is_core_initialized)(void);
    int usable;

    snprintf(config, sizeof config, "%s/uuv_cosim_python.cfg", resources);
    if (!open_libpython(config, &rt, &py)) return 0;
    is_initialized = (int (*)(void))dlsym(py, "Py_IsInitialized");
    if (is_initialized && is_initialized()) return 1; /* the host's, or another FMU's loader started it */
    save_thread = (void *(*)(void))dlsym(py, "PyEval_SaveThread");
    if (!is_initialized || !save_thread) {
        fail("'%s' lacks the Python C API functions this loader needs", rt.libpython);
        return 0;
    }
    /* CPython private, optional: a start that failed after its core came up (another FMU's
     * loader, say) leaves a half-made interpreter that a second start would build upon */
    is_core_initialized = (int (*)(void))dlsym(py, "_Py_IsCoreInitialized");
    if (is_core_initialized && is_core_initialized()) {
        fail("an earlier start of the Python of '%s' failed in this process; it cannot be started "
             "again (see that FMU's message, then restart the host)", rt.libpython);
        return 0;
    }
    if (rt.bundled ? !start_bundled(py, &rt) : (!check_home(py, &rt) || !initialize(py, &rt))) return 0;
    usable = check_fmu_imports(py, &rt, resources);
    save_thread(); /* release the GIL: pythonfmu takes it per call (PyGILState_Ensure) */
    return usable;
}
