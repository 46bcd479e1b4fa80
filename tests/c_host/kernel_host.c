/* A C host of the native kernel (flexfmu/native/src/flexfmu_kernel.h), built by the tests
 * with the sanitizers.
 *
 *   kernel_host run IMAGE END INTERVAL OUT.csv   run two instances side by side over the
 *       output grid (the image's PID closed at each instant when it has one), write the
 *       first's sensors as CSV, and check that the second matches it bit for bit and that
 *       a state saved at mid-run and restored gives the same second half;
 *   kernel_host check IMAGE                      load an image and report what is wrong.
 * Exit 0 on success, 1 on a kernel error (with its message on stderr), 2 on a mismatch. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "flexfmu_kernel.h"

static unsigned char *read_file(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *data = malloc(n > 0 ? (size_t)n : 1);
    if (data && fread(data, 1, (size_t)n, f) != (size_t)n) {
        free(data);
        data = NULL;
    }
    fclose(f);
    *size = (size_t)n;
    return data;
}

static int fail(const char *what, const char *message)
{
    fprintf(stderr, "%s: %s\n", what, message);
    return 1;
}

int main(int argc, char **argv)
{
    char message[512];
    size_t size = 0;
    if (argc < 3) {
        fprintf(stderr, "usage: kernel_host run|check IMAGE ...\n");
        return 1;
    }
    unsigned char *data = read_file(argv[2], &size);
    if (!data) return fail(argv[2], "cannot read the file");
    fx_plant *plant = NULL;
    fx_status st = fx_plant_load(data, size, &plant, message, sizeof message);
    free(data);
    if (st) return fail(argv[2], message);
    if (!strcmp(argv[1], "check")) {
        fx_plant_free(plant);
        return 0;
    }
    if (argc < 6) {
        fx_plant_free(plant);
        fprintf(stderr, "usage: kernel_host run IMAGE END INTERVAL OUT.csv\n");
        return 1;
    }
    double end = atof(argv[3]), interval = atof(argv[4]);
    int n_sensors = fx_plant_count(plant, FX_COUNT_SENSORS), code = 0;
    size_t n = (size_t)floor(end / interval + 1e-9), half = n / 2;
    double *times = malloc((n + 1) * sizeof *times);
    int *flags = malloc((n + 1) * sizeof *flags);
    double *a = calloc((n + 1) * (size_t)n_sensors + 1, sizeof *a),
           *b = calloc((n + 1) * (size_t)n_sensors + 1, sizeof *b);
    fx_instance *one = NULL, *two = NULL;
    double *saved = NULL;
    if (!times || !flags || !a || !b) {
        code = fail("host", "out of memory");
        goto done;
    }
    for (size_t k = 0; k <= n; ++k) {
        times[k] = (double)k * interval;
        flags[k] = FX_EVENT_CONTROL | FX_EVENT_RECORD;
    }
    if (fx_instance_new(plant, &one, message, sizeof message) ||
        fx_instance_new(plant, &two, message, sizeof message)) {
        code = fail("instance", message);
        goto done;
    }
    size_t rows_a = 0, rows_b = 0;
    /* the first instance in one go; the second in halves, with a state round trip */
    if (fx_run_events(one, times, flags, n + 1, a, NULL, NULL, &rows_a)) {
        code = fail("run", fx_message(one));
        goto done;
    }
    if (fx_run_events(two, times, flags, half, b, NULL, NULL, &rows_b)) {
        code = fail("run", fx_message(two));
        goto done;
    }
    size_t state_size = fx_state_size(two);
    saved = malloc(state_size * sizeof *saved);
    if (!saved || fx_get_state(two, saved, state_size)) {
        code = fail("state", "cannot save the state");
        goto done;
    }
    size_t scratch_rows = rows_b;
    if (fx_run_events(two, times + half, flags + half, n + 1 - half, b, NULL, NULL,
                      &scratch_rows)) {
        code = fail("run", fx_message(two));
        goto done;
    }
    if (fx_set_state(two, saved, state_size)) {
        code = fail("state", fx_message(two));
        goto done;
    }
    if (fx_run_events(two, times + half, flags + half, n + 1 - half, b, NULL, NULL, &rows_b)) {
        code = fail("run", fx_message(two));
        goto done;
    }
    if (rows_a != n + 1 || rows_b != n + 1 ||
        memcmp(a, b, (n + 1) * (size_t)n_sensors * sizeof *a)) {
        fprintf(stderr, "mismatch: the instances or the restored state differ\n");
        code = 2;
        goto done;
    }
    FILE *out = fopen(argv[5], "w");
    if (!out) {
        code = fail(argv[5], "cannot write");
        goto done;
    }
    fprintf(out, "t");
    for (int k = 0; k < n_sensors; ++k)
        fprintf(out, ",%s", fx_plant_name(plant, FX_COUNT_SENSORS, k));
    fprintf(out, "\n");
    for (size_t r = 0; r < rows_a; ++r) {
        fprintf(out, "%.17g", times[r]);
        for (int k = 0; k < n_sensors; ++k) fprintf(out, ",%.17g", a[r * (size_t)n_sensors + k]);
        fprintf(out, "\n");
    }
    fclose(out);
    fx_counters c;
    fx_get_counters(one, &c);
    printf("steps %ld iterations %ld factorizations %ld\n", c.steps, c.iterations,
           c.factorizations);
done:
    free(saved);
    free(times);
    free(flags);
    free(a);
    free(b);
    fx_instance_free(one);
    fx_instance_free(two);
    fx_plant_free(plant);
    return code;
}
