/* A C program that uses the exported burn the way a user's simulation would.
 *
 * Build (tests/test_export.py does this, with the generated sources of `spinopt export`):
 *     cc -O2 -I EXPORT_DIR burn_driver.c EXPORT_DIR/spinopt_burn.c -o burn_driver -lm
 * Run with the 9 parameters in PARAM_NAMES order (SI: rad/s, rad, m, rad/s):
 *     ./burn_driver 12.566 0.001745 0 0 0 0 0 0 0
 * Prints the burnout state and sigma_final [rad], one "name value" pair a line.
 * Exit codes: 0 ok, 1 a generated function returned an error, 2 bad arguments.
 */
#include <stdio.h>
#include <stdlib.h>

#include "spinopt_burn.h"
#include "spinopt_layout.h"

static const char *STATE_NAMES[SPINOPT_N_STATES] = {
    "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "p", "q", "r"};

static casadi_int max_int(casadi_int a, casadi_int b) { return a > b ? a : b; }

int main(int argc, char **argv) {
    casadi_real params[SPINOPT_N_PARAMS], x0[SPINOPT_N_STATES], xf[SPINOPT_N_STATES], sigma;
    casadi_int sz_arg, sz_res, sz_iw, sz_w, a2, r2, iw2, w2;
    int i, mem, status;

    if (argc != SPINOPT_N_PARAMS + 1) {
        fprintf(stderr, "usage: %s SPIN_RATE DELTA PHI_DELTA D PHI_D EPSILON PHI_EPSILON Q0 PHI_Q0 "
                        "(SI units)\n", argv[0]);
        return 2;
    }
    for (i = 0; i < SPINOPT_N_PARAMS; ++i) {
        char *end;
        params[i] = (casadi_real)strtod(argv[i + 1], &end);
        if (*end != '\0') {
            fprintf(stderr, "parameter %d: not a number: %s\n", i, argv[i + 1]);
            return 2;
        }
    }
    if (params[SPINOPT_PARAM_SPIN_RATE] > SPINOPT_BURN_MAX_SPIN_RATE)
        fprintf(stderr, "warning: spin rate above the %g rad/s this burn was exported for\n",
                SPINOPT_BURN_MAX_SPIN_RATE);

    /* Work arrays large enough for both functions. */
    spinopt_burn_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    spinopt_initial_state_work(&a2, &r2, &iw2, &w2);
    sz_arg = max_int(sz_arg, a2); sz_res = max_int(sz_res, r2);
    sz_iw = max_int(sz_iw, iw2); sz_w = max_int(sz_w, w2);
    {
        const casadi_real **arg = malloc(sizeof(casadi_real *) * (size_t)sz_arg);
        casadi_real **res = malloc(sizeof(casadi_real *) * (size_t)sz_res);
        casadi_int *iw = malloc(sizeof(casadi_int) * (size_t)(sz_iw > 0 ? sz_iw : 1));
        casadi_real *w = malloc(sizeof(casadi_real) * (size_t)(sz_w > 0 ? sz_w : 1));
        if (!arg || !res || !iw || !w) { fprintf(stderr, "out of memory\n"); return 1; }

        arg[0] = params; res[0] = x0;
        mem = spinopt_initial_state_checkout();
        status = spinopt_initial_state(arg, res, iw, w, mem);
        spinopt_initial_state_release(mem);
        if (status) { fprintf(stderr, "spinopt_initial_state failed (%d)\n", status); return 1; }

        arg[0] = x0; arg[1] = params; res[0] = xf; res[1] = &sigma;
        mem = spinopt_burn_checkout();
        status = spinopt_burn(arg, res, iw, w, mem);
        spinopt_burn_release(mem);
        if (status) { fprintf(stderr, "spinopt_burn failed (%d)\n", status); return 1; }
        free(arg); free(res); free(iw); free(w);
    }
    for (i = 0; i < SPINOPT_N_STATES; ++i) printf("%s %.17g\n", STATE_NAMES[i], (double)xf[i]);
    printf("sigma_final %.17g\n", (double)sigma);
    printf("steps %d\n", SPINOPT_BURN_STEPS);
    return 0;
}
