/* One communication step of the master's plan in C (cosim/master/kernel.py).
 *
 * A step is the algorithm's plan: for each component in turn, set its connected inputs
 * from the exchange's slots (fmi2SetReal), step it (fmi2DoStep), read its outputs into
 * its slots (fmi2GetReal). From Python each of these is a ctypes call with its frames
 * around it; here the whole plan is one call. What the kernel cannot judge it hands back
 * to Python at the call it happened: a status above fmi2Warning, a log entry (the
 * component's logger counts them), or an output that is not finite. Python then says
 * what failed, the same way as without the kernel, and resumes the plan after the call
 * when nothing did.
 */
#include <math.h>
#include <stddef.h>

typedef int (*transfer_function)(void *instance, const unsigned int *vrs, size_t n, double *values);
typedef int (*step_function)(void *instance, double t, double h, int no_set_state_prior);

enum { SET_INPUTS = 0, DO_STEP = 1, GET_OUTPUTS = 2 };
enum { NOT_FINITE = -2 };  /* *status when an output read is NaN or infinite */

typedef struct {
    int kind;
    void *function;          /* fmi2SetReal, fmi2DoStep or fmi2GetReal of the component's library */
    void *instance;
    const unsigned int *vrs;
    size_t n;
    double *values;          /* SET_INPUTS: the input buffer; GET_OUTPUTS: the component's own slots */
    const size_t *sources;   /* SET_INPUTS: the slot of each input */
    const long *log_count;   /* entries the component's logger has received */
} Call;

/* Run calls[first..n) at (t, h). Returns n when all went through, else the index of the
 * call to judge: *status is its FMI status (or NOT_FINITE) and *log_before the log count
 * before it. */
int cosim_step(const Call *calls, int first, int n, const double *slots, double t, double h,
               int *status, long *log_before)
{
    for (int i = first; i < n; i++) {
        const Call *call = &calls[i];
        long seen = *call->log_count;
        int result;
        if (call->kind == DO_STEP) {
            result = ((step_function)call->function)(call->instance, t, h, 1);
        } else {
            if (call->kind == SET_INPUTS)
                for (size_t k = 0; k < call->n; k++)
                    call->values[k] = slots[call->sources[k]];
            result = ((transfer_function)call->function)(call->instance, call->vrs, call->n, call->values);
        }
        if (result > 1 || *call->log_count != seen) {  /* 1: fmi2Warning */
            *status = result;
            *log_before = seen;
            return i;
        }
        if (call->kind == GET_OUTPUTS)
            for (size_t k = 0; k < call->n; k++)
                if (!isfinite(call->values[k])) {
                    *status = NOT_FINITE;
                    *log_before = seen;
                    return i;
                }
    }
    return n;
}
