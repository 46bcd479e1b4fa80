/* flexfmu native kernel: the contract between the compiled plant and its users.
 *
 * A plant image (see docs/plant_image.md) is read once into an immutable fx_plant, which
 * any number of fx_instance objects share; each instance owns its state and workspace, so
 * instances may run on different threads. There is no global state.
 *
 * Every function that can fail returns an fx_status; the reason is then in
 * fx_message(instance) (or, for fx_plant_load, in the caller's buffer). Nothing aborts:
 * failed allocations, bad images, non-finite values and solver failures are all reported.
 *
 * Units are SI throughout; time in s.
 */
#ifndef FLEXFMU_KERNEL_H
#define FLEXFMU_KERNEL_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32)
#define FX_API __declspec(dllexport)
#else
#define FX_API __attribute__((visibility("default")))
#endif

#define FX_IMAGE_VERSION 3

typedef enum {
    FX_OK = 0,
    FX_ERROR_IMAGE = 1,    /* the plant image is malformed, truncated or corrupted */
    FX_ERROR_MEMORY = 2,   /* an allocation failed */
    FX_ERROR_ARGUMENT = 3, /* a bad argument: index out of range, non-finite value, ... */
    FX_ERROR_SOLVER = 4    /* the step failed: Newton, singular matrix, non-finite state */
} fx_status;

typedef struct fx_plant fx_plant;
typedef struct fx_instance fx_instance;

/* Solver counters of an instance since it was created. */
typedef struct {
    long steps, iterations, factorizations, rejected;
} fx_counters;

/* Read and check an image (size bytes at data); the plant keeps its own copy. */
FX_API fx_status fx_plant_load(const void *data, size_t size, fx_plant **plant, char *message,
                               size_t message_size);
FX_API void fx_plant_free(fx_plant *plant);
FX_API int fx_plant_count(const fx_plant *plant, int what); /* see FX_COUNT_* */
enum {
    FX_COUNT_INPUTS = 0,
    FX_COUNT_SENSORS = 1,
    FX_COUNT_COORDINATES = 2,
    FX_COUNT_CONSTRAINTS = 3,
    FX_COUNT_MODES = 4,
    FX_COUNT_POSITIONS = 5
};
/* Name of input or sensor k (what: FX_COUNT_INPUTS or FX_COUNT_SENSORS), NULL if none. */
FX_API const char *fx_plant_name(const fx_plant *plant, int what, int k);

/* A new instance at the image's initial state, with the image's solver settings.
 * On failure *instance is NULL and the reason is in message. */
FX_API fx_status fx_instance_new(const fx_plant *plant, fx_instance **instance, char *message,
                                 size_t message_size);
FX_API void fx_instance_free(fx_instance *instance);
/* Back to the initial state (settings and inputs as the image gives them). */
FX_API fx_status fx_reset(fx_instance *instance);
FX_API const char *fx_message(const fx_instance *instance);

/* Generalized-alpha settings: step h [s] (> 0; with error control the first and largest
 * step), rho_inf in [0, 1], Newton tolerance > 0, local error tolerance (0: fixed step),
 * and whether the iteration matrix's factors are kept across steps (0 or 1). */
FX_API fx_status fx_set_solver(fx_instance *instance, double step, double rho_inf,
                               double newton_tol, double tolerance, int keep_factors);

/* The current settings (those of fx_set_solver; the image's after fx_reset). */
FX_API void fx_solver_settings(const fx_instance *instance, double *step, double *rho_inf,
                               double *newton_tol, double *tolerance, int *keep_factors);

/* Start at time t0 [s] instead of 0 (the initial accelerations formed again there); only
 * before the first step. */
FX_API fx_status fx_set_start_time(fx_instance *instance, double t0);

/* Held input k (zero-order hold: applies from the next step on). */
FX_API fx_status fx_set_input(fx_instance *instance, int k, double value);
FX_API double fx_get_input(const fx_instance *instance, int k);
FX_API double fx_time(const fx_instance *instance);

/* Step until time t_end (the last step shortened to land on it). On failure the
 * instance is left at the last completed step. */
FX_API fx_status fx_advance_to(fx_instance *instance, double t_end);

/* All sensor values at the current state, into out[n_sensors]. */
FX_API fx_status fx_sensors(fx_instance *instance, double *out);

/* Sensor k's value at the current state, into *value. */
FX_API fx_status fx_sensor_value(fx_instance *instance, int k, double *value);

/* The largest constraint residual |Phi| at the current state. */
FX_API double fx_constraint_residual(fx_instance *instance);

/* The positions q of all bodies into out[FX_COUNT_POSITIONS]: per body its frame origin
 * r (3) [m], rotation matrix A (3 x 3, row-major: global = A body) and modal coordinates
 * a (n_modes), body after body. */
FX_API void fx_positions(const fx_instance *instance, double *out);

/* The velocities w of all bodies into out[FX_COUNT_COORDINATES]: per body its frame
 * origin's velocity (3) [m/s] in global axes and angular velocity (3) [rad/s] in body axes
 * (neither for a body fixed to ground) and its modal rates, body after body. */
FX_API void fx_velocities(const fx_instance *instance, double *out);

/* Run over event instants times[0..n-1] (increasing): at each, advance to it; if
 * flags[k] & FX_EVENT_CONTROL the discrete PID of the image updates its output input; if
 * flags[k] & FX_EVENT_RECORD the sensors are written to values (one row of n_sensors),
 * the constraint residual to residuals and the positions to positions (one row of
 * FX_COUNT_POSITIONS; either may be NULL), and *rows is advanced. Stops at the first
 * failure with the rows so far. */
enum { FX_EVENT_CONTROL = 1, FX_EVENT_RECORD = 2 };
FX_API fx_status fx_run_events(fx_instance *instance, const double *times, const int *flags,
                               size_t n, double *values, double *residuals, double *positions,
                               size_t *rows);

/* The whole integrator and controller state as doubles (bit-exact round trip). */
FX_API size_t fx_state_size(const fx_instance *instance);
FX_API fx_status fx_get_state(const fx_instance *instance, double *out, size_t size);
FX_API fx_status fx_set_state(fx_instance *instance, const double *in, size_t size);

FX_API void fx_get_counters(const fx_instance *instance, fx_counters *counters);

#ifdef __cplusplus
}
#endif
#endif
