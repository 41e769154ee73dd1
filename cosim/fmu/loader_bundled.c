/*
 * The uuv-cosim loader's start of the CPython an FMU carries (resources/python-runtime/,
 * written by `uuv-cosim build`, cosim/fmu/runtime.py). Compiled against the headers of
 * that same CPython, so PyPreConfig and PyConfig are filled field by field; the functions
 * are looked up in the libpython the loader opened (this file links to nothing).
 *
 * The interpreter is isolated from the machine it lands on: PyPreConfig and PyConfig in
 * isolated mode (no PYTHON* variables, no user site, no current folder on sys.path), no
 * site module (no site-packages, no virtual environment found through PATH or a
 * pyvenv.cfg), the module search path set to the FMU's own standard-library zip and
 * extension modules only, the executable named inside the runtime (so CPython does not
 * search PATH for one), UTF-8 mode (the host's locale picks no codec the runtime may
 * lack), no bytecode written, no signal handlers installed (the host keeps its own).
 */
#include <Python.h>
#include <dlfcn.h>
#include <stdio.h>
#include <string.h>

int start_bundled_python(void *py, const char *home, const char *const paths[], size_t n_paths, char *error,
                         size_t size);

/* a pointer to the library's `name`, of the type this header declares (typeof: no reference to it) */
#define LOOK_UP(name) __typeof__(&name) p_##name = (__typeof__(&name))dlsym(py, #name)

static int failed(PyStatus status, const char *step, char *error, size_t size) {
    snprintf(error, size, "%s: %s%s%s", step, status.func ? status.func : "", status.func ? ": " : "",
             status.err_msg ? status.err_msg : "exit requested");
    return 0;
}

int start_bundled_python(void *py, const char *home, const char *const paths[], size_t n_paths, char *error,
                         size_t size) {
    LOOK_UP(Py_GetVersion);
    LOOK_UP(PyPreConfig_InitIsolatedConfig);
    LOOK_UP(Py_PreInitialize);
    LOOK_UP(PyConfig_InitIsolatedConfig);
    LOOK_UP(PyConfig_SetBytesString);
    LOOK_UP(PyWideStringList_Append);
    LOOK_UP(Py_DecodeLocale);
    LOOK_UP(PyMem_RawFree);
    LOOK_UP(Py_InitializeFromConfig);
    LOOK_UP(PyConfig_Clear);
    LOOK_UP(PyStatus_Exception);
    char executable[4096];
    int major = 0, minor = 0;
    PyPreConfig preconfig;
    PyConfig config;
    PyStatus status;

    if (!p_Py_GetVersion || !p_PyPreConfig_InitIsolatedConfig || !p_Py_PreInitialize || !p_PyConfig_InitIsolatedConfig ||
        !p_PyConfig_SetBytesString || !p_PyWideStringList_Append || !p_Py_DecodeLocale || !p_PyMem_RawFree ||
        !p_Py_InitializeFromConfig || !p_PyConfig_Clear || !p_PyStatus_Exception) {
        snprintf(error, size, "it lacks the Python initialization API (PyConfig)");
        return 0;
    }
    /* the structures below are this header's: the library must be the same minor version */
    if (sscanf(p_Py_GetVersion(), "%d.%d", &major, &minor) != 2 || major != PY_MAJOR_VERSION ||
        minor != PY_MINOR_VERSION) {
        snprintf(error, size, "it is Python %d.%d, but this loader was built for Python %d.%d", major, minor,
                 PY_MAJOR_VERSION, PY_MINOR_VERSION);
        return 0;
    }
    memset(&preconfig, 0, sizeof preconfig);
    p_PyPreConfig_InitIsolatedConfig(&preconfig);
    preconfig.utf8_mode = 1;
    status = p_Py_PreInitialize(&preconfig);
    if (p_PyStatus_Exception(status)) return failed(status, "pre-initialization", error, size);

    memset(&config, 0, sizeof config);
    p_PyConfig_InitIsolatedConfig(&config);
    config.site_import = 0;
    config.write_bytecode = 0;
    config.install_signal_handlers = 0;
    config.module_search_paths_set = 1;
    snprintf(executable, sizeof executable, "%s/bin/python%d", home, PY_MAJOR_VERSION);
    status = p_PyConfig_SetBytesString(&config, &config.home, home);
    if (!p_PyStatus_Exception(status)) status = p_PyConfig_SetBytesString(&config, &config.executable, executable);
    if (!p_PyStatus_Exception(status)) status = p_PyConfig_SetBytesString(&config, &config.program_name, executable);
    for (size_t i = 0; i < n_paths && !p_PyStatus_Exception(status); i++) {
        wchar_t *wide = p_Py_DecodeLocale(paths[i], NULL);
        if (!wide) {
            snprintf(error, size, "cannot decode the path '%s'", paths[i]);
            p_PyConfig_Clear(&config);
            return 0;
        }
        status = p_PyWideStringList_Append(&config.module_search_paths, wide);
        p_PyMem_RawFree(wide);
    }
    if (p_PyStatus_Exception(status)) {
        p_PyConfig_Clear(&config);
        return failed(status, "configuration", error, size);
    }
    status = p_Py_InitializeFromConfig(&config);
    p_PyConfig_Clear(&config);
    if (p_PyStatus_Exception(status)) return failed(status, "start", error, size);
    return 1;
}
