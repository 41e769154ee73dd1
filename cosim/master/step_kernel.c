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
#include <stdbool.h>
#include <stddef.h>

typedef int (*transfer_function)(void *instance, const unsigned int *vrs, size_t n, double *values);
typedef int (*step_function)(void *instance, double t, double h, int no_set_state_prior);
/* FMI 3.0: fmi3GetFloat64/fmi3SetFloat64 (a value per reference: nValues = n) and fmi3DoStep */
typedef int (*transfer3_function)(void *instance, const unsigned int *vrs, size_t n, double *values, size_t n_values);
typedef int (*step3_function)(void *instance, double t, double h, bool no_set_state_prior,
                              bool *event_handling_needed, bool *terminate_simulation, bool *early_return,
                              double *last_successful_time);

enum { SET_INPUTS = 0, DO_STEP = 1, GET_OUTPUTS = 2 };  /* FMI 2.0; + FMI3 for FMI 3.0's */
enum { FMI3 = 3 };
enum { NOT_FINITE = -2,    /* *status when an output read is NaN or infinite */
       TERMINATED = -3 };  /* *status when fmi3DoStep asked to end the simulation (terminateSimulation) */

typedef struct {
    int kind;
    void *function;          /* fmi2SetReal, fmi2DoStep or fmi2GetReal of the component's library */
    void *instance;
    const unsigned int *vrs;
    size_t n;
    double *values;          /* SET_INPUTS: the input buffer; GET_OUTPUTS: the component's own slots */
    const size_t *sources;   /* SET_INPUTS: the slot of each input */
    const long *log_count;   /* entries the component's logger has received */
    double last_time;        /* DO_STEP of FMI 3.0: its lastSuccessfulTime, when it asked to terminate */
} Call;

/* Run calls[first..n) at (t, h). Returns n when all went through, else the index of the
 * call to judge: *status is its FMI status (or NOT_FINITE, TERMINATED) and *log_before the
 * log count before it. */
int cosim_step(Call *calls, int first, int n, const double *slots, double t, double h,
               int *status, long *log_before)
{
    for (int i = first; i < n; i++) {
        Call *call = &calls[i];
        int kind = call->kind % FMI3;
        long seen = *call->log_count;
        bool terminate = false;
        int result;
        if (kind == SET_INPUTS)
            for (size_t k = 0; k < call->n; k++)
                call->values[k] = slots[call->sources[k]];
        if (call->kind == DO_STEP) {
            result = ((step_function)call->function)(call->instance, t, h, 1);
        } else if (call->kind == DO_STEP + FMI3) {
            bool event_handling_needed = false, early_return = false;
            result = ((step3_function)call->function)(call->instance, t, h, true, &event_handling_needed,
                                                      &terminate, &early_return, &call->last_time);
        } else if (call->kind >= FMI3) {
            result = ((transfer3_function)call->function)(call->instance, call->vrs, call->n, call->values, call->n);
        } else {
            result = ((transfer_function)call->function)(call->instance, call->vrs, call->n, call->values);
        }
        if (result > 1 || *call->log_count != seen || terminate) {  /* 1: fmi2Warning, fmi3Warning */
            *status = (terminate && result <= 1) ? TERMINATED : result;
            *log_before = seen;
            return i;
        }
        if (kind == GET_OUTPUTS)
            for (size_t k = 0; k < call->n; k++)
                if (!isfinite(call->values[k])) {
                    *status = NOT_FINITE;
                    *log_before = seen;
                    return i;
                }
    }
    return n;
}
