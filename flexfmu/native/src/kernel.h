/* Internal data of the kernel: the plant (constant, from the image) and the instance
 * (state and workspace). Matrices are row-major; (r, c) of an R x C matrix is [r * C + c]. */
#ifndef FLEXFMU_KERNEL_INTERNAL_H
#define FLEXFMU_KERNEL_INTERNAL_H

#include <stddef.h>

#include "flexfmu_kernel.h"

#define FX_MESSAGE_SIZE 512

/* One body of the floating frame of reference (flexfmu/mbs/body.py): frame (r, A) and m
 * modal coordinates; rigid when m = 0. Invariants about the frame origin (Shabana ch. 5),
 * flattened as in BodyModel.__post_init__. */
typedef struct {
    int grounded;  /* frame fixed to ground: only the m modal coordinates move */
    int at_centre; /* rigid, frame at the centre of mass: constant M, Euler's equations */
    int n_modes, n_dof;
    int offset;      /* first velocity coordinate of the body in w */
    int mode_offset; /* first modal coordinate of the body in the concatenated a */
    double mass;
    const double *S0, *A0, *J0; /* (3,), (3, 3), (3, 3) */
    const double *St, *Sr;      /* (3, m) */
    const double *Aq, *Bq;      /* (m, 9): first_moment_q, inertia_q + its transpose */
    const double *Cq;           /* (m, m * 9): inertia_qq symmetrised in k, l */
    const double *Bs, *Cs;      /* Bq (m, 6), Cq (m, m * 6): their symmetric 3 x 3 blocks
                                   packed (fx_pack_sym3) */
    const double *Dq;           /* (m, 3 m): rotation_coupling_q */
    const double *K, *D;        /* modal stiffness (m,) and damping (m, m) */
    const double *G;            /* (12, m, m) geometric stiffening per unit load case, or NULL */
    int n_node_masses;          /* point masses moving with their nodes' foreshortening */
    const double *node_masses;  /* each: mass, x (3,), phi (3, m), H (3, m, m) (NodeMass) */
} fx_body;

typedef struct {
    int body;                /* -1: ground */
    int on_node;             /* moves with the modes (linear FFRF node marker) */
    int dynamic;             /* used by a joint or a load: evaluated in every Newton iteration */
    int frame_columns;       /* bit c: a joint's rows need d(axis c)/dq (fx_frame_columns) */
    const double *point;     /* (3,) body axes [m] */
    const double *frame;     /* (3, 3) axes in body axes, columns */
    const double *phi, *psi; /* (3, m) node translation and rotation shapes */
    double *frame_rates;     /* (3 columns, 3, m): d c_i / d a = -skew(c0_i) Psi */
} fx_marker;

enum { FX_FIXED = 0, FX_REVOLUTE = 1, FX_SPHERICAL = 2, FX_PRISMATIC = 3 };
typedef struct {
    int kind, marker_i, marker_j, motion, first_row, n_rows;
} fx_joint;

/* A force that stresses a flexible body at an interface node (with stiffening): a joint's
 * reaction (sign times the multipliers of its active dx, dy, dz rows; -1: removed) or an
 * applied force (load index). H (3, m, m): the node's unit-force cases. */
typedef struct {
    int body, load, rows[3];
    double sign;
    const double *H;
} fx_stress_point;

enum { FX_FORCE = 0, FX_TORQUE = 1, FX_JOINT_MOTOR = 2, FX_SPRING_DAMPER = 3 };
typedef struct {
    int kind, marker_i, marker_j, signal;
    const double *data;
} fx_load;

#define FX_PI 3.14159265358979323846

enum { FX_CONSTANT = 0, FX_STEP = 1, FX_SINE = 2, FX_TABLE = 3, FX_INPUT = 4, FX_SPINUP = 5 };
typedef struct {
    int kind, index, count;
    const double *data;
} fx_signal;

enum {
    FX_S_POSITION = 0,
    FX_S_VELOCITY = 1,
    FX_S_DISPLACEMENT = 2,
    FX_S_NODE_DISPLACEMENT = 3,
    FX_S_MODAL = 4,
    FX_S_JOINT_ANGLE = 5,
    FX_S_JOINT_RATE = 6,
    FX_S_INPUT = 7,
    FX_S_BEAM_STRESS = 8,
    FX_S_SHELL_STRESS = 9,
    FX_S_ENERGY = 10,
    FX_S_REACTION = 11,
    FX_S_ACCELERATION = 12,
    FX_S_SOLID_STRESS = 13
};
typedef struct {
    int kind, a, b, c;
    const double *data;
    const double *H; /* (3, m, m): the node's foreshortening u2_i = -a^T H_i a / 2, or NULL */
} fx_sensor;

struct fx_plant {
    void *blob; /* the image's float and integer data, owned */
    int n_bodies, n_markers, n_joints, n_loads, n_signals, n_inputs, n_sensors;
    int n, n_rows, n_active, n_modes_total;
    fx_body *bodies;
    fx_marker *markers;
    fx_joint *joints;
    fx_load *loads;
    fx_signal *signals;
    fx_sensor *sensors;
    int *active_rows;
    const double *gravity;
    int gravity_on;
    double step, rho_inf, newton_tol, tolerance; /* tolerance 0: fixed step */
    int max_iterations, keep_factors;
    int stiffening; /* the flexible bodies' first-order geometric stiffening is on */
    int n_stress_points;
    fx_stress_point *stress_points;
    const double *input_start;
    const double *q0, *w0; /* per body r (3), A (9), a (m); then w (n) */
    int has_controller, controller_sensor, controller_output;
    double kp, ki, kd, period, reference;
    char **input_names, **sensor_names;
    double *frame_rate_storage;
    double *packed_storage; /* the bodies' Bs, Cs */
};

/* One body's bordered block [[A_b, J_b^T], [J_b, 0]] over the constraint rows that touch
 * it, in a fx_saddle: its order nb + t, its row stride (the order rounded up to even), and
 * where it lies in U. */
typedef struct {
    int order, stride;
    size_t U;
} fx_bordered;

/* A factored saddle-point matrix [[A, J^T], [J, 0]], A block-diagonal by bodies (saddle.c). */
typedef struct {
    const fx_plant *p;
    fx_bordered *blocks; /* per body */
    double *U;           /* the bordered blocks eliminated (saddle.c), packed */
    double *S;           /* L D L^T factors of J A^-1 J^T (nc rows, stride_S apart) */
    int stride_S;
    int *rows, *n_rows; /* per body the constraint rows that touch it, and how many */
    double *v, *y;      /* scratch: a bordered block's vector, and nc */
    int dense;          /* 1: factored whole, by LU with partial pivoting, into lu and piv */
    double *lu;         /* (n + nc)^2, allocated when first needed */
    int *piv;           /* (n + nc) row interchanges */
} fx_saddle;

/* Positions: per body r (3), A (9), a (m), packed in one array of q_size. */
typedef struct {
    double p[3], C[9]; /* global position and axes (columns) */
    double *Jp, *Jr;   /* (3, nb) */
    double *Ju;        /* (3 columns, 3, nb) */
    int nb;
} fx_marker_state;

typedef struct {
    double t;
    double *q, *w, *w_dot, *acc, *lam, *held; /* held: the inputs w_dot, acc belong to */
    double newton_rate;
    int rate_age;
    int has_q_eval;
    double *q_eval; /* the last Newton iterate's positions */
} fx_state;

struct fx_instance {
    const fx_plant *plant;
    char message[FX_MESSAGE_SIZE];
    size_t q_size;
    double h, h_max, rho_inf, newton_tol; /* h: the current step (changes with control) */
    double tolerance;                     /* local error tolerance, 0: fixed step */
    int keep_factors;                     /* keep the iteration matrix's factors across steps */
    double am, af, gamma, beta;
    fx_state state, trial; /* trial: the step being attempted */
    double *inputs;        /* the inputs set for the next step */
    double pid_integral, pid_previous;
    int pid_has_previous;
    fx_counters counters;
    /* workspace */
    fx_marker_state *ms;     /* marker states at the configuration last evaluated */
    int n_ms;                /* their count (freeing an instance reads nothing of the plant) */
    double *M, *f;           /* (n, n), (n,) */
    double *phi_all, *J_all; /* all constraint rows (n_rows,), (n_rows, n) */
    double *phi, *J;         /* the active rows (nc,), (nc, n) */
    double *Meval, *Jeval;   /* M and Phi_q of the last Newton iterate (the input jump's) */
    double *Jplus, *Jminus;  /* Phi_q at q moved by +-eps w (J_dot w at the start) */
    double *res, *rhs;       /* (n,), (n + nc,) */
    double *rhs0;            /* (n + nc,): an index-1 right-hand side kept for a second pass */
    fx_saddle iteration;     /* the Newton iteration matrix, factored */
    fx_saddle index1;        /* [[M, J^T], [J, 0]] of an index-1 solve, factored */
    int factors_valid;       /* iteration holds the factors for the step factors_h */
    double factors_h;
    int index1_at_eval;  /* index1 holds the factors of Meval, Jeval as they are now */
    double *E;           /* (n, n) iteration matrix - M: damping and stiffness terms (upper) */
    int eval_valid;      /* Meval, Jeval belong to state.q_eval (or q) */
    int markers_at_eval; /* the dynamic marker states are those at state.q_eval */
    double *dq, *acc_part, *dqh, *qtmp;
    double *Jtmp;           /* 3 n */
    double *vtmp, *vtmp2;   /* per body: Mwa (3 m); dJ, Mwa_dot, dJ packed (18 m) */
    double *ntmp;           /* a node mass's two velocity maps and rates: 6 n_dof + 6 m */
    double *Kstiff, *Kdamp; /* modal stiffness (n,) and damping (n, n) on the modal rows */
};

/* saddle.c */
fx_status fx_saddle_init(fx_saddle *s, const fx_plant *p);
void fx_saddle_free(fx_saddle *s);
int fx_saddle_factor(fx_saddle *s, fx_saddle *d, const double *A, const double *E, const double *J);
void fx_saddle_solve(const fx_saddle *s, double *rhs);

/* linalg.c */
void fx_expm_so3(const double *theta, double *R);
void fx_skew(const double *v, double *S);
void fx_cross(const double *a, const double *b, double *out);
void fx_mat3_mul(const double *a, const double *b, double *out);
void fx_mat3_vec(const double *A, const double *v, double *out);
void fx_mat3_tvec(const double *A, const double *v, double *out);
void fx_pack_sym3(const double *full, double *packed);
void fx_unpack_sym3(const double *packed, double *full);

/* model.c: kinematics, constraints, forces */
void fx_retract(const fx_plant *p, const double *q, const double *dq, double *out);
void fx_marker_states(fx_instance *in, const double *q, int dynamic_only);
void fx_evaluate_marker(fx_instance *in, const double *q, int k);
void fx_marker_position(const fx_plant *p, const double *q, int k, double *out);
void fx_mass_and_forces(fx_instance *in, const double *q, const double *w, double t,
                        const double *inputs, double *M, double *f);
void fx_load_forces(fx_instance *in, const double *w, double t, const double *inputs, double *f);
void fx_constraints(fx_instance *in, double t, const double *inputs, double *phi, double *J);
int fx_frame_columns(const fx_joint *j, int on_marker_i);
void fx_constraint_time_derivatives(const fx_plant *p, double t, double *dtt);
double fx_signal_value(const fx_plant *p, int k, double t, const double *inputs);
double fx_signal_curvature(const fx_plant *p, int k, double t);
void fx_add_stiffening(const fx_instance *in, const double *q, const double *w, const double *w_dot,
                       const double *lam, double t, double sign, double *out);
size_t fx_node_mass_floats(size_t m);
void fx_foreshortening(const fx_plant *p, const double *q, int b, const double *H, double *u2,
                       double *global);
const double *fx_body_modes(const fx_plant *p, const double *q, int b);

/* integrator.c */
fx_status fx_index1(fx_instance *in, const double *q, const double *w, double t, double *out);
fx_status fx_initial_accelerations(fx_instance *in);
fx_status fx_advance(fx_instance *in, double t_end);
void fx_set_coefficients(fx_instance *in);

/* instance.c */
fx_status fx_fail(fx_instance *in, fx_status status, const char *format, ...);

#endif
