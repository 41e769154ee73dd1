/*
 * The uuv-cosim loader's direct path for FMI 2.0 (included once, by pythonfmu_loader.c,
 * after loader_python.h): fmi2GetReal, fmi2SetReal and fmi2DoStep call the block
 * slave's own get_real, set_real and do_step, with the GIL, without pythonfmu's C++
 * around each call. pythonfmu builds each value reference with Py_BuildValue, looks
 * the method up by a new string and builds four attribute names to drain the log per
 * call: about half of what a step of our FMUs cost a host went there. Everything else
 * (instantiate, initialization, the other types, reset, terminate, free) still goes
 * through pythonfmu, and so does the log: after a direct call that left messages,
 * an fmi2GetInteger of no value (a call with no effect on our slaves) has pythonfmu
 * deliver them, with its own filtering, to the host's logger.
 *
 * Once per list of value references, the loader asks the slave for a function that reads
 * (real_reader) or writes (real_writer) that list whole, and keeps it: a host gets and
 * sets the same lists every step, and the call then builds no list of references and
 * looks nothing up (fmus/common/slave.py).
 *
 * The slave: resources/uuv_cosim_fast_path.txt names the module whose
 * take_made_instance() returns the instance pythonfmu made last on this thread
 * (fmus/common/fmi2_export.py); it is taken right after fmi2Instantiate and fmi2Reset
 * (which makes a new one). With no such file, no function, or UUV_COSIM_FAST_PATH=0 in
 * the environment, every call goes through pythonfmu, as before.
 *
 * The semantics are pythonfmu 0.7.0's: a Python exception ends the instance (fmi2Fatal,
 * with its message); do_step's False is fmi2Discard; fmi2GetRealStatus(
 * fmi2LastSuccessfulTime) gives the end of the last completed step.
 */
#include <sys/types.h>

enum { fmi2OK = 0, fmi2Discard = 2, fmi2Fatal = 4, fmi2LastSuccessfulTime = 2 };

/* The slave's whole read (real_reader) or write (real_writer) of one list of value
 * references, asked for once per list: a host gets and sets the same lists every step. */
typedef struct {
    size_t n;
    fmi2ValueReference *vr;     /* the list (a copy) */
    PyObj function;             /* owned; NULL: the slave has none (through get_real / set_real) */
    unsigned long used;         /* when it was last asked for (the instance's count of calls) */
} mover;

/* lists per instance and direction; beyond, the one used longest ago gives its place up */
enum { MOVERS_KEPT = 16 };

/* What the host holds: pythonfmu's instance and, when the direct path is on, the slave. */
typedef struct {
    fmi2Component real;
    PyObj slave, log_queue;     /* owned references; slave NULL: everything through pythonfmu */
    mover readers[MOVERS_KEPT], writers[MOVERS_KEPT];
    int n_readers, n_writers;
    unsigned long calls;        /* the movers' clock */
    fmi2Real last_successful_time;
    int fatal;                  /* a Python exception ended the instance */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    char name[256];
} instance;

static struct {
    int (*ensure)(void);
    void (*release)(int);
    PyObj (*import)(const char *), (*get_attr)(PyObj, const char *), (*call_method)(PyObj, PyObj, ...),
        (*call_object)(PyObj, PyObj), (*list_new)(ssize_t), (*list_get)(PyObj, ssize_t),
        (*from_index)(size_t), (*from_double)(double), (*error_occurred)(void), (*to_str)(PyObj),
        (*intern)(const char *), (*vectorcall_method)(PyObj, PyObj const *, size_t, PyObj),
        (*vectorcall)(PyObj, PyObj const *, size_t, PyObj), (*call_function)(PyObj, ...);
    int (*list_set)(PyObj, ssize_t, PyObj), (*is_true)(PyObj);
    ssize_t (*list_size)(PyObj);
    double (*as_double)(PyObj);
    void (*fetch)(PyObj *, PyObj *, PyObj *), (*clear_error)(void), (*decref)(PyObj);
    const char *(*utf8)(PyObj);
    PyObj none, get_real, set_real, do_step, log_queue, real_reader, real_writer;
    char module[256];           /* of take_made_instance; "": no direct path */
} fast;

/* Resolve the C API and read the module's name, once, after Python started (GIL held). */
static void set_up_fast_path(const char *resources) {
    char file[PATH_MAX + 40];
    const char *off = getenv("UUV_COSIM_FAST_PATH");
    FILE *f;
    fast.module[0] = '\0';
    if (off && !strcmp(off, "0")) return;
    snprintf(file, sizeof file, "%s/uuv_cosim_fast_path.txt", resources);
    if (!(f = fopen(file, "r"))) return;
    if (!fgets(fast.module, sizeof fast.module, f)) fast.module[0] = '\0';
    fclose(f);
    fast.module[strcspn(fast.module, "\r\n")] = '\0';
#define RESOLVE(field, symbol) *(void **)&fast.field = dlsym(RTLD_DEFAULT, symbol);
    RESOLVE(ensure, "PyGILState_Ensure") RESOLVE(release, "PyGILState_Release")
    RESOLVE(import, "PyImport_ImportModule") RESOLVE(get_attr, "PyObject_GetAttrString")
    RESOLVE(call_method, "PyObject_CallMethodObjArgs") RESOLVE(call_object, "PyObject_CallObject")
    RESOLVE(list_new, "PyList_New") RESOLVE(list_get, "PyList_GetItem") RESOLVE(list_set, "PyList_SetItem")
    RESOLVE(list_size, "PyList_Size") RESOLVE(from_index, "PyLong_FromSize_t")
    RESOLVE(from_double, "PyFloat_FromDouble") RESOLVE(as_double, "PyFloat_AsDouble")
    RESOLVE(is_true, "PyObject_IsTrue") RESOLVE(error_occurred, "PyErr_Occurred")
    RESOLVE(fetch, "PyErr_Fetch") RESOLVE(clear_error, "PyErr_Clear") RESOLVE(to_str, "PyObject_Str")
    RESOLVE(utf8, "PyUnicode_AsUTF8") RESOLVE(decref, "Py_DecRef") RESOLVE(intern, "PyUnicode_InternFromString")
    RESOLVE(none, "_Py_NoneStruct")
    RESOLVE(call_function, "PyObject_CallFunctionObjArgs")
    RESOLVE(vectorcall_method, "PyObject_VectorcallMethod") /* 3.9 and newer; else call_method */
    RESOLVE(vectorcall, "PyObject_Vectorcall")              /* 3.9 and newer; else call_function */
#undef RESOLVE
    if (!(fast.ensure && fast.release && fast.import && fast.get_attr && fast.call_method && fast.call_object &&
          fast.list_new && fast.list_get && fast.list_set && fast.list_size && fast.from_index &&
          fast.from_double && fast.as_double && fast.is_true && fast.error_occurred && fast.fetch &&
          fast.clear_error && fast.to_str && fast.utf8 && fast.decref && fast.intern && fast.none &&
          fast.call_function)) {
        fast.module[0] = '\0';
        return;
    }
    int gil = fast.ensure();
    if (!(fast.get_real = fast.intern("get_real")) || !(fast.set_real = fast.intern("set_real")) ||
        !(fast.do_step = fast.intern("do_step")) || !(fast.log_queue = fast.intern("_get_log_queue")) ||
        !(fast.real_reader = fast.intern("real_reader")) || !(fast.real_writer = fast.intern("real_writer"))) {
        fast.clear_error();
        fast.module[0] = '\0';
    }
    fast.release(gil);
}

/* slave.name(*args): by vectorcall where the interpreter has it (no tuple, no bound method). */
static PyObj call(PyObj slave, PyObj name, PyObj first, PyObj second) {
    PyObj args[3] = {slave, first, second};
    size_t n = second ? 3 : 2;
    if (fast.vectorcall_method) return fast.vectorcall_method(name, args, n, NULL);
    return fast.call_method(slave, name, first, second, NULL);
}

/* function(first) or function(): by vectorcall where the interpreter has it. */
static PyObj call_with(PyObj function, PyObj first) {
    if (fast.vectorcall) return fast.vectorcall(function, &first, first ? 1 : 0, NULL);
    return fast.call_function(function, first, NULL);
}

static void drop_movers(mover *kept, int *count) {
    for (int i = 0; i < *count; i++) {
        if (kept[i].function) fast.decref(kept[i].function);
        free(kept[i].vr);
    }
    *count = 0;
}

static void drop_slave(instance *x) {
    drop_movers(x->readers, &x->n_readers);
    drop_movers(x->writers, &x->n_writers);
    if (x->slave) fast.decref(x->slave);
    if (x->log_queue) fast.decref(x->log_queue);
    x->slave = x->log_queue = NULL;
}

/* The slave pythonfmu just made on this thread, and its log queue; none: the calls go
 * through pythonfmu. */
static void take_slave(instance *x) {
    PyObj module, take = NULL, slave = NULL;
    int gil;
    if (!fast.module[0]) return;
    gil = fast.ensure();
    drop_slave(x);
    if ((module = fast.import(fast.module))) {
        take = fast.get_attr(module, "take_made_instance");
        fast.decref(module);
    }
    if (take) {
        slave = fast.call_object(take, NULL);
        fast.decref(take);
    }
    if (slave && slave != fast.none) {
        x->log_queue = fast.call_method(slave, fast.log_queue, NULL);
        if (x->log_queue && fast.list_size(x->log_queue) >= 0) x->slave = slave, slave = NULL;
        else drop_slave(x);
    }
    if (slave) fast.decref(slave);
    if (fast.error_occurred()) fast.clear_error();
    fast.release(gil);
}

/* A Python exception in a direct call: its message to the host, and the instance ends
 * (fmi2Fatal), as pythonfmu ends it. The GIL is held. */
static fmi2Status python_failed(instance *x, const char *call) {
    PyObj type = NULL, value = NULL, traceback = NULL, text = NULL;
    const char *why = NULL;
    char message[1024], escaped[2048];
    size_t n = 0;
    fast.fetch(&type, &value, &traceback);
    if (value && (text = fast.to_str(value))) why = fast.utf8(text);
    snprintf(message, sizeof message, "uuv-cosim loader: [%s] %s", call, why ? why : "a Python error");
    for (const char *p = message; *p && n + 2 < sizeof escaped; p++) { /* a printf format for the logger */
        if (*p == '%') escaped[n++] = '%';
        escaped[n++] = *p;
    }
    escaped[n] = '\0';
    if (x->logger) x->logger(x->environment, x->name, fmi2Fatal, "logStatusFatal", escaped);
    if (text) fast.decref(text);
    if (type) fast.decref(type);
    if (value) fast.decref(value);
    if (traceback) fast.decref(traceback);
    if (fast.error_occurred()) fast.clear_error();
    x->fatal = 1;
    return fmi2Fatal;
}

/* After a direct call (GIL released): what the slave logged, delivered by pythonfmu. */
static void deliver_log(instance *x, int pending) {
    if (pending) real.fmi2GetInteger(x->real, NULL, 0, NULL);
}

/* [vr[0], ..., vr[n-1]] as Python ints; NULL with an exception set. */
static PyObj references(const fmi2ValueReference vr[], size_t n) {
    PyObj list = fast.list_new((ssize_t)n), item;
    for (size_t i = 0; list && i < n; i++) {
        if (!(item = fast.from_index(vr[i])) || fast.list_set(list, (ssize_t)i, item) != 0) {
            fast.decref(list);
            return NULL;
        }
    }
    return list;
}

/* The slave's mover for vr[0..n-1] (slave.real_reader(refs) or real_writer(refs), by
 * ``make``), asked for once per list and kept; NULL when there is none for the list (the
 * slave made none: the call then goes through get_real / set_real, whose exception, if
 * any, names the fault). With every place taken, the list used longest ago gives its place
 * up: a host sets each parameter once, in a list of its own, before it steps with the
 * same few lists every step (the vehicle has 45 parameters). */
static PyObj mover_for(instance *x, mover *kept, int *count, PyObj make, const fmi2ValueReference vr[], size_t n) {
    PyObj refs, made;
    fmi2ValueReference *copy;
    int place = 0;
    x->calls++;
    for (int i = 0; i < *count; i++)
        if (kept[i].n == n && (!n || !memcmp(kept[i].vr, vr, n * sizeof *vr))) {
            kept[i].used = x->calls;
            return kept[i].function;
        }
    if (!(refs = references(vr, n))) {
        fast.clear_error();
        return NULL;
    }
    made = call(x->slave, make, refs, NULL);
    fast.decref(refs);
    if (!made) fast.clear_error(); /* kept as none: get_real / set_real then tell what is wrong */
    if (made == fast.none) fast.decref(made), made = NULL;
    if (!(copy = malloc(n * sizeof *vr + 1))) {
        if (made) fast.decref(made);
        return NULL;
    }
    if (n) memcpy(copy, vr, n * sizeof *vr); /* vr may be NULL when n is 0 */
    if (*count < MOVERS_KEPT) {
        place = (*count)++;
    } else {
        for (int i = 1; i < MOVERS_KEPT; i++)
            if (kept[i].used < kept[place].used) place = i;
        if (kept[place].function) fast.decref(kept[place].function);
        free(kept[place].vr);
    }
    kept[place].n = n, kept[place].vr = copy, kept[place].function = made, kept[place].used = x->calls;
    return made;
}

static fmi2Status direct_get_real(instance *x, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    fmi2Status status = fmi2OK;
    int gil = fast.ensure(), pending;
    PyObj reader = mover_for(x, x->readers, &x->n_readers, fast.real_reader, vr, n), refs = NULL, got;
    if (reader) got = call_with(reader, NULL);
    else got = (refs = references(vr, n)) ? call(x->slave, fast.get_real, refs, NULL) : NULL;
    if (refs) fast.decref(refs);
    if (!got) status = python_failed(x, "getReal");
    for (size_t i = 0; got && i < n; i++) {
        PyObj value = fast.list_get(got, (ssize_t)i); /* borrowed; NULL if got is no list of n */
        v[i] = value ? fast.as_double(value) : -1.0;
        if (v[i] == -1.0 && fast.error_occurred()) {
            status = python_failed(x, "getReal");
            break;
        }
    }
    if (got) fast.decref(got);
    pending = fast.list_size(x->log_queue) > 0;
    fast.release(gil);
    deliver_log(x, pending);
    return status;
}

static fmi2Status direct_set_real(instance *x, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    fmi2Status status = fmi2OK;
    int gil = fast.ensure(), pending;
    PyObj writer = mover_for(x, x->writers, &x->n_writers, fast.real_writer, vr, n),
          refs = writer ? NULL : references(vr, n), values = writer || refs ? fast.list_new((ssize_t)n) : NULL,
          done = NULL, item;
    for (size_t i = 0; values && i < n; i++) {
        if (!(item = fast.from_double(v[i])) || fast.list_set(values, (ssize_t)i, item) != 0) {
            fast.decref(values);
            values = NULL;
        }
    }
    if (values) done = writer ? call_with(writer, values) : call(x->slave, fast.set_real, refs, values);
    if (!done) status = python_failed(x, "setReal");
    else fast.decref(done);
    if (values) fast.decref(values);
    if (refs) fast.decref(refs);
    pending = fast.list_size(x->log_queue) > 0;
    fast.release(gil);
    deliver_log(x, pending);
    return status;
}

static fmi2Status direct_do_step(instance *x, fmi2Real t, fmi2Real h) {
    fmi2Status status;
    int gil = fast.ensure(), pending, ok;
    PyObj start = fast.from_double(t), size = start ? fast.from_double(h) : NULL,
          done = size ? call(x->slave, fast.do_step, start, size) : NULL;
    if (size) fast.decref(size);
    if (start) fast.decref(start);
    ok = done ? fast.is_true(done) : -1;
    if (done) fast.decref(done);
    if (ok < 0) status = python_failed(x, "doStep");
    else if (ok) status = fmi2OK, x->last_successful_time = t + h;
    else status = fmi2Discard, x->last_successful_time = t;
    pending = fast.list_size(x->log_queue) > 0;
    fast.release(gil);
    deliver_log(x, pending);
    return status;
}
