/*
 * stepping_core.c: the master's macro-step loop in C (orchestrator/engine/core.py builds the plan and calls it).
 *
 * The same calls in the same order as the Python loops of orchestrator/engine/master.py and stepping.py: a
 * step is a program of operations over the components (set inputs, get outputs at t or t + h, doStep, record
 * the row, accumulate input means, solve an algebraic loop), each guarded by its component's rate. Values move
 * through the batches' own ctypes arrays (value references and values, the master's Batch objects), so a
 * failing call leaves them where the Python error messages read them. Called through ctypes.PyDLL, with the
 * interpreter lock held (Python FMUs and fmpy's logger callbacks take it anyway).
 *
 * sftc_run_block runs steps k0 .. until one of: the steps are done, the row block is full (it returns right
 * after that row, mid-step, and the next call goes on from there: the row is written before the step's other
 * calls, as the Python loop writes it), a progress tick
 * (every 1000 steps), one step when asked (pacing), a warning status (Python reports it), max_wall seconds of
 * wall time, Ctrl-C (PyErr_CheckSignals, whose address Python passes: its handler has raised
 * KeyboardInterrupt, which ctypes re-raises on return). It returns 0 (block done) or an error code with the
 * details in the state; Python raises the Python loop's exception from them.
 *
 * Compiled with -ffp-contract=off (no fused multiply-add): scale * x + offset rounds as Python's does.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

enum { T_REAL = 0, T_INTEGER = 1, T_BOOLEAN = 2 };
enum { OP_SET = 1, OP_GET_T = 2, OP_GET_NEXT = 3, OP_STEP = 4, OP_ROW = 5, OP_ADD = 6, OP_LOOP = 7 };
enum { E_NONE = 0, E_STATUS = 1, E_STEP_STATUS = 2, E_NONFINITE = 3, E_RANGE = 4, E_INPUT_RANGE = 5,
       E_STEP_ENDED = 6, E_LOOP = 7, E_INTERRUPT = 8 };
#define MAX_WARNINGS 64

typedef int (*get2_t)(void *, const uint32_t *, size_t, void *);
typedef int (*get3_t)(void *, const uint32_t *, size_t, void *, size_t);
typedef int (*step2_t)(void *, double, double, int);
typedef int (*step3_t)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef int (*signals_t)(void);

typedef struct {
    int32_t fmi3, type, n, first;  /* first: the first buffer slot of an output batch */
    void *fn, *instance;
    const uint32_t *vrs;
    void *values;                  /* the Batch's ctypes array: double or int32 (fmi2Boolean is an int) */
    bool *flags;                   /* FMI 3.0 Boolean: C bool array of n */
    const int32_t *src;            /* an input batch: the buffer slot of every element */
    const uint8_t *conv;           /* per element: 1 if scale * x + offset applies (NULL: none) */
    const double *scale, *offset;
    double *sums;                  /* an input batch of a component with mean inputs (Real): running sums */
    double crumb;                  /* its breadcrumb code (orchestrator/engine/breadcrumb.py), written before the call */
} Batch;

typedef struct {
    int32_t fmi3, rate, mean, count;     /* count: base steps accumulated into the means */
    void *step_fn, *instance;
    double step_crumb;                   /* the breadcrumb code of its doStep */
    int32_t in_first, n_in, out_first, n_out;   /* batch index ranges */
    int32_t rng_first, n_rng, irng_first, n_irng;  /* output and input range index ranges */
} Comp;

typedef struct {
    int32_t n_members, members_first, slots_first, n_slots, given_first, max_iterations;
    double tolerance;
    int64_t steps, passes, most;
} Loop;

typedef struct {
    /* the plan */
    int32_t n_ops;
    const int32_t *ops;            /* (code, argument) pairs */
    Comp *comps;
    Batch *batches;
    const int32_t *rng_slot; const double *rng_lo, *rng_hi;
    Loop *loops;
    const int32_t *loop_members, *loop_slots;
    double *given, *previous;      /* loop scratch: gathered inputs per member, outputs of the previous pass */
    double *buf;
    const int32_t *rec_idx; int32_t n_rec, record_every;
    double *rows;                  /* (1 + n_rec) doubles per row */
    double t0, h, max_wall;
    int64_t n_steps;
    void *check_signals;
    double *crumb;                 /* the breadcrumb's doubles [code, time] (NULL: none) */
    int32_t timing;                /* --profile: wall time of every set inputs, doStep, get outputs into times */
    double *times;                 /* 3 per component: set inputs, doStep, get outputs [s] */
    /* per block, in */
    int64_t k;                     /* the next step; out: the step reached */
    int32_t resume_op;             /* in and out: step k goes on from this operation (0: from its start) */
    int32_t max_rows, one_step, ticks;
    /* per block, out */
    int32_t n_rows, n_warnings;
    int32_t warn_batch[MAX_WARNINGS];   /* batch index, or -1 - component for a doStep */
    int32_t err, err_comp, err_batch, err_status, err_index, err_terminate, err_early;
    double err_time, err_step, err_value, err_last_time;
} State;

static double wall(void);

static int call_batch(State *s, Batch *b, int set) {
    if (s->crumb) s->crumb[0] = b->crumb;  /* a get or set: its time is the last step's + h (breadcrumb.py) */
    if (!b->fmi3)
        return ((get2_t)b->fn)(b->instance, b->vrs, (size_t)b->n, b->values);
    if (b->type != T_BOOLEAN)
        return ((get3_t)b->fn)(b->instance, b->vrs, (size_t)b->n, b->values, (size_t)b->n);
    int32_t *v = (int32_t *)b->values;
    if (set)
        for (int j = 0; j < b->n; j++) b->flags[j] = v[j] != 0;
    int status = ((get3_t)b->fn)(b->instance, b->vrs, (size_t)b->n, b->flags, (size_t)b->n);
    if (!set)
        for (int j = 0; j < b->n; j++) v[j] = b->flags[j];
    return status;
}

static double gathered(const Batch *b, const double *buf, int j) {
    double x = buf[b->src[j]];
    return (b->conv && b->conv[j]) ? b->scale[j] * x + b->offset[j] : x;
}

static void store(Batch *b, int j, double x) {
    if (b->type == T_REAL) ((double *)b->values)[j] = x;
    else ((int32_t *)b->values)[j] = (int32_t)x;
}

static int status_of(State *s, int bi, int status, double t) {
    if (status == 0) return 0;
    if (status <= 1) {  /* as the Python loop: any status not above warning is reported as a warning */
        if (s->n_warnings < MAX_WARNINGS) s->warn_batch[s->n_warnings] = bi;
        s->n_warnings++;
        return 0;
    }
    s->err = E_STATUS; s->err_batch = bi; s->err_status = status; s->err_time = t;
    return -1;
}

/* _set_inputs: the input range checks, then one set per batch; with mean inputs InputMean.set_inputs */
static int set_inputs(State *s, int c, double t) {
    Comp *cp = &s->comps[c];
    double *buf = s->buf;
    if (!cp->mean) {
        for (int r = cp->irng_first; r < cp->irng_first + cp->n_irng; r++) {
            double x = buf[s->rng_slot[r]];
            if (!(s->rng_lo[r] <= x && x <= s->rng_hi[r])) {
                s->err = E_INPUT_RANGE; s->err_comp = c; s->err_index = r - cp->irng_first; s->err_time = t;
                s->err_value = x;
                return -1;
            }
        }
    }
    int n = cp->count ? cp->count : 1;
    for (int bi = cp->in_first; bi < cp->in_first + cp->n_in; bi++) {
        Batch *b = &s->batches[bi];
        if (cp->mean && b->sums) {
            for (int j = 0; j < b->n; j++) { store(b, j, b->sums[j] / n); b->sums[j] = 0.0; }
        } else {
            for (int j = 0; j < b->n; j++) store(b, j, gathered(b, buf, j));
        }
        if (b->n && status_of(s, bi, call_batch(s, b, 1), t)) return -1;
    }
    if (cp->mean) cp->count = 0;
    return 0;
}

/* _get_outputs with its checks: non-finite Real outputs, then the declared ranges */
static int get_outputs(State *s, int c, double t) {
    Comp *cp = &s->comps[c];
    double *buf = s->buf;
    for (int bi = cp->out_first; bi < cp->out_first + cp->n_out; bi++) {
        Batch *b = &s->batches[bi];
        if (!b->n) continue;
        if (status_of(s, bi, call_batch(s, b, 0), t)) return -1;
        if (b->type == T_REAL) {
            const double *v = (const double *)b->values;
            int bad = 0;
            for (int j = 0; j < b->n; j++) { buf[b->first + j] = v[j]; bad |= !isfinite(v[j]); }
            if (bad) { s->err = E_NONFINITE; s->err_batch = bi; s->err_time = t; return -1; }
        } else {
            const int32_t *v = (const int32_t *)b->values;
            for (int j = 0; j < b->n; j++) buf[b->first + j] = (double)v[j];
        }
    }
    for (int r = cp->rng_first; r < cp->rng_first + cp->n_rng; r++) {
        double x = buf[s->rng_slot[r]];
        if (!(s->rng_lo[r] <= x && x <= s->rng_hi[r])) {
            s->err = E_RANGE; s->err_comp = c; s->err_index = r; s->err_time = t; s->err_value = x;
            return -1;
        }
    }
    return 0;
}

static int do_step(State *s, int c, double t, double h) {
    Comp *cp = &s->comps[c];
    int status;
    if (s->crumb) { s->crumb[1] = t; s->crumb[0] = cp->step_crumb; }
    if (!cp->fmi3) {
        status = ((step2_t)cp->step_fn)(cp->instance, t, h, 1);
    } else {
        bool event = false, terminate = false, early = false;
        double last = 0.0;
        status = ((step3_t)cp->step_fn)(cp->instance, t, h, true, &event, &terminate, &early, &last);
        if ((terminate || early) && status <= 2) {
            s->err = E_STEP_ENDED; s->err_comp = c; s->err_status = status; s->err_time = t; s->err_step = h;
            s->err_terminate = terminate; s->err_early = early; s->err_last_time = last;
            return -1;
        }
    }
    if (status == 0) return 0;
    if (status <= 1) {
        if (s->n_warnings < MAX_WARNINGS) s->warn_batch[s->n_warnings] = -1 - c;
        s->n_warnings++;
        return 0;
    }
    s->err = E_STEP_STATUS; s->err_comp = c; s->err_status = status; s->err_time = t; s->err_step = h;
    return -1;
}

/* InputMean.add: the Real inputs' values (converted) summed every base step */
static void add_means(State *s, int c) {
    Comp *cp = &s->comps[c];
    for (int bi = cp->in_first; bi < cp->in_first + cp->n_in; bi++) {
        Batch *b = &s->batches[bi];
        if (b->sums)
            for (int j = 0; j < b->n; j++) b->sums[j] += gathered(b, s->buf, j);
    }
    cp->count++;
}

/* the member's inputs as gathered now equal those it was given (the same for every batch); updates them */
static int same_inputs(State *s, int c, double *given, int first_pass) {
    Comp *cp = &s->comps[c];
    int same = !first_pass, m = 0;
    for (int bi = cp->in_first; bi < cp->in_first + cp->n_in; bi++) {
        Batch *b = &s->batches[bi];
        for (int j = 0; j < b->n; j++, m++) {
            double x = gathered(b, s->buf, j);
            if (!(x == given[m])) same = 0;
            given[m] = x;
        }
    }
    return same;
}

static int n_inputs(State *s, int c) {
    int m = 0;
    for (int bi = s->comps[c].in_first; bi < s->comps[c].in_first + s->comps[c].n_in; bi++) m += s->batches[bi].n;
    return m;
}

typedef int (*port_call)(State *, int, double);

/* ``call(s, c, t)``, its wall time added to times[3 c + which] when timing (as StepProfile.wrap does) */
static int timed(State *s, port_call call, int c, int which, double t) {
    if (!s->timing) return call(s, c, t);
    const double t0 = wall();
    int rc = call(s, c, t);
    s->times[3 * c + which] += wall() - t0;
    return rc;
}

/* LoopSolver.__call__: fixed-point passes until no loop output changes by more than tol * (1 + |x|) */
static int solve_loop(State *s, int l, double t) {
    Loop *lp = &s->loops[l];
    const int32_t *members = s->loop_members + lp->members_first, *slots = s->loop_slots + lp->slots_first;
    double *buf = s->buf, *previous = s->previous;
    double worst = 0.0;
    int where = 0;
    for (int pass = 1; pass <= lp->max_iterations; pass++) {
        double *given = s->given + lp->given_first;
        for (int j = 0; j < lp->n_members; j++) {
            int c = members[j];
            int skip = same_inputs(s, c, given, pass == 1);
            given += n_inputs(s, c);
            if (skip) continue;
            if (timed(s, set_inputs, c, 0, t) || timed(s, get_outputs, c, 2, t)) return -1;
        }
        if (pass == 1) {
            for (int i = 0; i < lp->n_slots; i++) previous[i] = buf[slots[i]];
            continue;
        }
        worst = 0.0;
        for (int i = 0; i < lp->n_slots; i++) {
            double x = buf[slots[i]];
            double change = fabs(x - previous[i]) / (1.0 + fabs(x));
            if (change > worst) { worst = change; where = slots[i]; }
        }
        if (worst <= lp->tolerance) {
            lp->steps++; lp->passes += pass;
            if (pass > lp->most) lp->most = pass;
            return 0;
        }
        for (int i = 0; i < lp->n_slots; i++) previous[i] = buf[slots[i]];
    }
    s->err = E_LOOP; s->err_index = l; s->err_time = t; s->err_value = worst; s->err_batch = where;
    return -1;
}

static double wall(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int sftc_run_block(State *s) {
    const double start = wall(), t0 = s->t0, h = s->h;
    const int64_t n_steps = s->n_steps;
    int first_op = s->resume_op;
    s->n_rows = 0; s->n_warnings = 0; s->err = E_NONE; s->resume_op = 0;
    for (int64_t k = s->k; k < n_steps; k++, first_op = 0) {
        const double t = t0 + (double)k * h, t_next = t + h;
        const int64_t left = n_steps - k;
        s->k = k;
        for (int o = first_op; o < s->n_ops; o++) {
            const int code = s->ops[2 * o], a = s->ops[2 * o + 1];
            const int64_t n = code == OP_ROW || code == OP_LOOP ? 1 : s->comps[a].rate;
            int rc = 0;
            switch (code) {
            case OP_SET:  /* a component with mean inputs: InputMean.set_inputs, which the profile does not time */
                if (k % n == 0) rc = s->comps[a].mean ? set_inputs(s, a, t) : timed(s, set_inputs, a, 0, t);
                break;
            case OP_GET_T: if (k % n == 0) rc = timed(s, get_outputs, a, 2, t); break;
            case OP_GET_NEXT: if ((k + 1) % n == 0 || left == 1) rc = timed(s, get_outputs, a, 2, t_next); break;
            case OP_STEP:
                if (k % n == 0) {
                    const double t1 = s->timing ? wall() : 0.0;
                    rc = do_step(s, a, t, (double)(n < left ? n : left) * h);
                    if (s->timing) s->times[3 * a + 1] += wall() - t1;
                }
                break;
            case OP_ADD: add_means(s, a); break;
            case OP_LOOP: rc = solve_loop(s, a, t); break;
            case OP_ROW:
                if (k % s->record_every == 0) {
                    double *row = s->rows + (size_t)s->n_rows * (size_t)(1 + s->n_rec);
                    row[0] = t;
                    for (int i = 0; i < s->n_rec; i++) row[1 + i] = s->buf[s->rec_idx[i]];
                    if (++s->n_rows >= s->max_rows) {  /* the recorder writes now, as the Python loop's row() */
                        s->resume_op = o + 1;
                        return 0;
                    }
                }
                break;
            }
            if (rc) return s->err;
        }
        s->k = k + 1;
        if (s->one_step || s->n_warnings || (s->ticks && k % 1000 == 999))
            break;
        if (s->check_signals && ((signals_t)s->check_signals)() != 0) {
            s->err = E_INTERRUPT;
            return s->err;
        }
        if (wall() - start >= s->max_wall) break;
    }
    return 0;
}
