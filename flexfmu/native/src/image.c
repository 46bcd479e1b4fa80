/* Reading and checking a plant image (docs/plant_image.md).
 *
 * Layout, little-endian: "FXPLANT\0", u32 version, u32 record count; then records of
 * char name[24], u32 type (1: float64, 2: int64, 3: bytes), u32 zero, u64 count, and count
 * items padded to 8 bytes; then the CRC-32 of every byte before it, as a u64. Every size is
 * checked against the file length before it is used, every index against what it indexes,
 * every float for finiteness. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"

#define NAME_SIZE    24
#define MAX_RECORDS  64
#define MAX_UNKNOWNS 4096 /* the dense iteration matrix: 4096^2 doubles = 128 MiB */
#define MAX_MODES    2000

enum { T_F64 = 1, T_I64 = 2, T_BYTES = 3 };
static const double NONE_F64[1] = {0.0}; /* what an empty record points to */
static const int64_t NONE_I64[1] = {0};

typedef struct {
    char name[NAME_SIZE + 1];
    int type;
    uint64_t count;
    const unsigned char *data;
} record;

typedef struct {
    record records[MAX_RECORDS];
    int n;
    char *message;
    size_t message_size;
} reader;

static fx_status bad(reader *r, const char *format, ...)
{
    char text[400];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    snprintf(r->message, r->message_size, "plant image: %s", text);
    return FX_ERROR_IMAGE;
}

static uint64_t read_u64(const unsigned char *p)
{
    uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
    return v;
}

static uint32_t read_u32(const unsigned char *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* CRC-32 (IEEE 802.3, as zlib's crc32), bit by bit. */
static uint32_t crc32(const unsigned char *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; ++i) {
        c ^= p[i];
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static const record *find(reader *r, const char *name, int type, uint64_t count, int exact)
{
    for (int i = 0; i < r->n; ++i) {
        if (strcmp(r->records[i].name, name)) continue;
        if (r->records[i].type != type) {
            bad(r, "record %s has the wrong type %d", name, r->records[i].type);
            return NULL;
        }
        if (exact && r->records[i].count != count) {
            bad(r, "record %s holds %llu items, expected %llu", name,
                (unsigned long long)r->records[i].count, (unsigned long long)count);
            return NULL;
        }
        return &r->records[i];
    }
    bad(r, "record %s is missing", name);
    return NULL;
}

static const double *floats(reader *r, const char *name, uint64_t count)
{
    const record *rec = find(r, name, T_F64, count, 1);
    if (!rec) return NULL;
    const double *v = (const double *)rec->data;
    for (uint64_t i = 0; i < count; ++i)
        if (!isfinite(v[i])) {
            bad(r, "record %s holds a non-finite value at item %lld", name, (long long)i);
            return NULL;
        }
    return count ? v : NONE_F64; /* non-NULL for an empty record */
}

static const int64_t *ints(reader *r, const char *name, uint64_t count)
{
    const record *rec = find(r, name, T_I64, count, 1);
    if (!rec) return NULL;
    return count ? (const int64_t *)rec->data : NONE_I64;
}

static int in_range(reader *r, const char *what, int64_t value, int64_t lo, int64_t hi)
{
    if (value >= lo && value < hi) return 1;
    bad(r, "%s = %lld is outside [%lld, %lld)", what, (long long)value, (long long)lo,
        (long long)hi);
    return 0;
}

static fx_status parse_records(reader *r, const unsigned char *data, size_t size)
{
    if (size < 24) return bad(r, "too short to be a plant image (%lld bytes)", (long long)size);
    if (memcmp(data, "FXPLANT\0", 8)) return bad(r, "not a flexfmu plant image (bad magic)");
    uint16_t probe = 1;
    unsigned char first;
    memcpy(&first, &probe, 1);
    if (first != 1) return bad(r, "the kernel reads images on little-endian machines only");
    uint32_t version = read_u32(data + 8);
    if (version != FX_IMAGE_VERSION)
        return bad(r, "unsupported format version %lld", (long long)version);
    uint64_t stored = read_u64(data + size - 8);
    if (stored != crc32(data, size - 8))
        return bad(r, "checksum mismatch: the file is truncated or corrupted");
    uint32_t n = read_u32(data + 12);
    if (n > MAX_RECORDS) return bad(r, "too many records: %lld", (long long)n);
    size_t pos = 16, end = size - 8;
    for (uint32_t i = 0; i < n; ++i) {
        if (end - pos < NAME_SIZE + 16)
            return bad(r, "truncated header of record %lld", (long long)i);
        record *rec = &r->records[i];
        memcpy(rec->name, data + pos, NAME_SIZE);
        rec->name[NAME_SIZE] = '\0';
        rec->type = (int)read_u32(data + pos + NAME_SIZE);
        rec->count = read_u64(data + pos + NAME_SIZE + 8);
        pos += NAME_SIZE + 16;
        if (rec->type < T_F64 || rec->type > T_BYTES)
            return bad(r, "record %s has an unknown type %d", rec->name, rec->type);
        uint64_t item = rec->type == T_BYTES ? 1 : 8;
        if (rec->count > (end - pos) / item)
            return bad(r, "record %s runs past the end of the file (%lld items)", rec->name,
                       (long long)rec->count);
        uint64_t bytes = (rec->count * item + 7) / 8 * 8;
        if (bytes > end - pos) return bad(r, "record %s runs past the end of the file", rec->name);
        rec->data = data + pos;
        pos += bytes;
    }
    r->n = (int)n;
    if (pos != end)
        return bad(r, "trailing bytes after the last record (%lld bytes)", (long long)(end - pos));
    return FX_OK;
}

/* Body floats: mass, S0, A0, J0, St, Sr, Aq, Bq, Cq, Dq, K, D: 22 + 25 m + 13 m^2. */
static uint64_t body_floats(uint64_t m) { return 22 + 25 * m + 13 * m * m; }

static char **split_names(reader *r, const record *rec, int count)
{
    char **names = calloc((size_t)count + 1, sizeof *names);
    if (!names) {
        snprintf(r->message, r->message_size, "out of memory");
        return NULL;
    }
    size_t pos = 0;
    for (int k = 0; k < count; ++k) {
        const char *start = (const char *)rec->data + pos;
        size_t len = 0;
        while (pos + len < rec->count && start[len]) ++len;
        if (pos + len >= rec->count) {
            bad(r, "record names holds fewer than %d names", count);
            free(names);
            return NULL;
        }
        names[k] = (char *)start;
        pos += len + 1;
    }
    return names;
}

fx_status fx_plant_load(const void *data, size_t size, fx_plant **out, char *message,
                        size_t message_size)
{
    static const int joint_rows[] = {6, 5, 3, 5};
    reader rd = {.n = 0, .message = message, .message_size = message_size};
    reader *r = &rd;
    *out = NULL;
    if (!data) return bad(r, "no data");
    fx_plant *p = calloc(1, sizeof *p);
    if (!p) {
        snprintf(message, message_size, "out of memory");
        return FX_ERROR_MEMORY;
    }
    p->blob = malloc(size ? size : 1);
    if (!p->blob) {
        free(p);
        snprintf(message, message_size, "out of memory");
        return FX_ERROR_MEMORY;
    }
    memcpy(p->blob, data, size);
    fx_status st = parse_records(r, p->blob, size);
    if (st) goto fail;
    st = FX_ERROR_IMAGE;
    const int64_t *dims = ints(r, "dims", 12);
    if (!dims) goto fail;
    const char *dim_names[] = {"bodies",  "markers", "joints",  "loads",
                               "signals", "inputs",  "sensors", "active rows"};
    for (int k = 0; k < 8; ++k)
        if (!in_range(r, dim_names[k], dims[k], 0, 1 << 20)) goto fail;
    p->n_bodies = (int)dims[0];
    p->n_markers = (int)dims[1];
    p->n_joints = (int)dims[2];
    p->n_loads = (int)dims[3];
    p->n_signals = (int)dims[4];
    p->n_inputs = (int)dims[5];
    p->n_sensors = (int)dims[6];
    p->n_active = (int)dims[7];
    if (!in_range(r, "has_controller", dims[8], 0, 2) ||
        !in_range(r, "max_iterations", dims[9], 1, 10000) ||
        !in_range(r, "keep_factors", dims[10], 0, 2))
        goto fail;
    p->has_controller = (int)dims[8];
    p->max_iterations = (int)dims[9];
    p->keep_factors = (int)dims[10];
    if (!in_range(r, "stiffening", dims[11], 0, 2)) goto fail;
    p->stiffening = (int)dims[11];

    const double *solver = floats(r, "solver", 4);
    const double *gravity = floats(r, "gravity", 3);
    if (!solver || !gravity) goto fail;
    p->step = solver[0];
    p->rho_inf = solver[1];
    p->newton_tol = solver[2];
    p->tolerance = solver[3];
    if (!(p->step > 0) || !(p->rho_inf >= 0 && p->rho_inf <= 1) || !(p->newton_tol > 0) ||
        p->tolerance < 0) {
        bad(r, "solver settings out of range (step > 0, 0 <= rho_inf <= 1, newton_tol > 0)");
        goto fail;
    }
    p->gravity = gravity;
    p->gravity_on = gravity[0] != 0 || gravity[1] != 0 || gravity[2] != 0;

    /* bodies */
    const int64_t *body_i = ints(r, "body_i", 3 * (uint64_t)p->n_bodies);
    if (!body_i) goto fail;
    p->bodies = calloc((size_t)p->n_bodies + 1, sizeof *p->bodies);
    if (!p->bodies) goto memory;
    uint64_t nf = 0, nn = 0;
    int offset = 0, modes = 0;
    for (int b = 0; b < p->n_bodies; ++b) {
        const int64_t *v = body_i + 3 * b;
        if (!in_range(r, "body grounded flag", v[0], 0, 2) ||
            !in_range(r, "body mode count", v[1], 0, MAX_MODES) ||
            !in_range(r, "body node mass count", v[2], 0, v[1] ? MAX_MODES + 1 : 1))
            goto fail;
        fx_body *body = &p->bodies[b];
        body->grounded = (int)v[0];
        body->n_modes = (int)v[1];
        body->n_node_masses = (int)v[2];
        nn += (uint64_t)v[2] * fx_node_mass_floats((size_t)v[1]);
        body->n_dof = body->n_modes + (body->grounded ? 0 : 6);
        body->offset = offset;
        body->mode_offset = modes;
        offset += body->n_dof;
        modes += body->n_modes;
        if (offset > MAX_UNKNOWNS) {
            bad(r, "more coordinates than the kernel's dense limit %lld",
                (long long)(MAX_UNKNOWNS));
            goto fail;
        }
        nf += body_floats((uint64_t)body->n_modes);
    }
    p->n = offset;
    p->n_modes_total = modes;
    const double *body_f = floats(r, "body_f", nf);
    if (!body_f) goto fail;
    for (int b = 0; b < p->n_bodies; ++b) {
        fx_body *body = &p->bodies[b];
        int m = body->n_modes;
        const double *v = body_f;
        body->mass = *v++;
        body->S0 = v;
        v += 3;
        body->A0 = v;
        v += 9;
        body->J0 = v;
        v += 9;
        body->St = v;
        v += 3 * m;
        body->Sr = v;
        v += 3 * m;
        body->Aq = v;
        v += 9 * m;
        body->Bq = v;
        v += 9 * m;
        body->Cq = v;
        v += 9 * m * m;
        body->Dq = v;
        v += 3 * m * m;
        body->K = v;
        v += m;
        body->D = v;
        v += m * m;
        body_f = v;
        if (!(body->mass > 0)) {
            bad(r, "body %d has no mass", b);
            goto fail;
        }
        int zero = 1;
        for (int k = 0; k < 3; ++k) zero &= body->S0[k] == 0;
        for (int k = 0; k < 9; ++k) zero &= body->A0[k] == 0;
        body->at_centre = m == 0 && !body->grounded && zero;
    }
    uint64_t packed = 0;
    for (int b = 0; b < p->n_bodies; ++b)
        packed += 6 * (uint64_t)p->bodies[b].n_modes * (p->bodies[b].n_modes + 1);
    p->packed_storage = calloc(packed + 1, sizeof(double));
    if (!p->packed_storage) goto memory;
    double *pack = p->packed_storage;
    for (int b = 0; b < p->n_bodies; ++b) { /* the symmetric blocks of Bq and Cq, packed */
        fx_body *body = &p->bodies[b];
        size_t blocks = (size_t)body->n_modes * (body->n_modes + 1);
        body->Bs = pack;
        body->Cs = pack + 6 * (size_t)body->n_modes;
        for (size_t k = 0; k < blocks; ++k)
            fx_pack_sym3(k < (size_t)body->n_modes ? body->Bq + 9 * k
                                                   : body->Cq + 9 * (k - body->n_modes),
                         pack + 6 * k);
        pack += 6 * blocks;
    }
    const double *node_f = floats(r, "node_mass_f", nn);
    if (!node_f) goto fail;
    for (int b = 0; b < p->n_bodies; ++b) { /* NodeMass records, in body order */
        fx_body *body = &p->bodies[b];
        body->node_masses = node_f;
        for (int k = 0; k < body->n_node_masses;
             ++k, node_f += fx_node_mass_floats((size_t)body->n_modes))
            if (!(node_f[0] > 0)) {
                bad(r, "body %d: node mass %d is not positive", b, k);
                goto fail;
            }
    }
    if (p->stiffening) { /* G (12, m, m) of every flexible body, in body order */
        uint64_t ng = 0;
        for (int b = 0; b < p->n_bodies; ++b)
            ng += 12 * (uint64_t)p->bodies[b].n_modes * (uint64_t)p->bodies[b].n_modes;
        const double *G = floats(r, "stiffening", ng);
        if (!G) goto fail;
        for (int b = 0; b < p->n_bodies; ++b) {
            int m = p->bodies[b].n_modes;
            if (!m) continue;
            p->bodies[b].G = G;
            G += 12 * (size_t)m * m;
        }
    }

    /* markers */
    const int64_t *marker_i = ints(r, "marker_i", 2 * (uint64_t)p->n_markers);
    if (!marker_i) goto fail;
    p->markers = calloc((size_t)p->n_markers + 1, sizeof *p->markers);
    if (!p->markers) goto memory;
    nf = 0;
    uint64_t rates = 0;
    for (int k = 0; k < p->n_markers; ++k) {
        if (!in_range(r, "marker body", marker_i[2 * k], -1, p->n_bodies) ||
            !in_range(r, "marker node flag", marker_i[2 * k + 1], 0, 2))
            goto fail;
        fx_marker *mk = &p->markers[k];
        mk->body = (int)marker_i[2 * k];
        int m = mk->body >= 0 ? p->bodies[mk->body].n_modes : 0;
        mk->on_node = marker_i[2 * k + 1] && m > 0;
        nf += 12 + (marker_i[2 * k + 1] ? 6 * (uint64_t)m : 0);
        rates += mk->on_node ? 9 * (uint64_t)m : 0;
    }
    const double *marker_f = floats(r, "marker_f", nf);
    if (!marker_f) goto fail;
    p->frame_rate_storage = calloc(rates + 1, sizeof(double));
    if (!p->frame_rate_storage) goto memory;
    double *rate = p->frame_rate_storage;
    for (int k = 0; k < p->n_markers; ++k) {
        fx_marker *mk = &p->markers[k];
        int m = mk->body >= 0 ? p->bodies[mk->body].n_modes : 0;
        mk->point = marker_f;
        mk->frame = marker_f + 3;
        marker_f += 12;
        if (marker_i[2 * k + 1]) {
            mk->phi = marker_f;
            mk->psi = marker_f + 3 * m;
            marker_f += 6 * m;
        }
        if (!mk->on_node) continue;
        /* frame_rates[i] = -skew(c0_i) Psi, c0_i the i-th frame column */
        mk->frame_rates = rate;
        rate += 9 * m;
        for (int i = 0; i < 3; ++i) {
            double c[3] = {mk->frame[0 * 3 + i], mk->frame[1 * 3 + i], mk->frame[2 * 3 + i]}, S[9];
            fx_skew(c, S);
            for (int row = 0; row < 3; ++row)
                for (int l = 0; l < m; ++l) {
                    double s = 0;
                    for (int j = 0; j < 3; ++j) s += S[row * 3 + j] * mk->psi[j * m + l];
                    mk->frame_rates[(i * 3 + row) * m + l] = -s;
                }
        }
    }

    /* signals */
    const int64_t *signal_i = ints(r, "signal_i", 3 * (uint64_t)p->n_signals);
    const double *signal_f = floats(r, "signal_f", 4 * (uint64_t)p->n_signals);
    const record *tables = find(r, "tables", T_F64, 0, 0);
    if (!signal_i || !signal_f || !tables) goto fail;
    p->signals = calloc((size_t)p->n_signals + 1, sizeof *p->signals);
    if (!p->signals) goto memory;
    for (int k = 0; k < p->n_signals; ++k) {
        fx_signal *s = &p->signals[k];
        if (!in_range(r, "signal kind", signal_i[3 * k], 0, 6)) goto fail;
        s->kind = (int)signal_i[3 * k];
        s->data = signal_f + 4 * k;
        if (s->kind == FX_SPINUP && !(s->data[1] > 0)) {
            bad(r, "spin-up signal %d has a ramp time that is not > 0", k);
            goto fail;
        }
        if (s->kind == FX_INPUT) {
            if (!in_range(r, "signal input index", signal_i[3 * k + 1], 0, p->n_inputs)) goto fail;
            s->index = (int)signal_i[3 * k + 1];
        }
        if (s->kind == FX_TABLE) {
            if (!in_range(r, "table length", signal_i[3 * k + 2], 1, 1 << 24) ||
                !in_range(r, "table offset", signal_i[3 * k + 1], 0, (int64_t)tables->count) ||
                !in_range(r, "table end", signal_i[3 * k + 1] + 2 * signal_i[3 * k + 2], 0,
                          (int64_t)tables->count + 1))
                goto fail;
            s->count = (int)signal_i[3 * k + 2];
            const double *t = (const double *)tables->data + signal_i[3 * k + 1];
            for (int i = 0; i < 2 * s->count; ++i)
                if (!isfinite(t[i])) {
                    bad(r, "table of signal %d holds a non-finite value", k);
                    goto fail;
                }
            for (int i = 1; i < s->count; ++i)
                if (!(t[i] > t[i - 1])) {
                    bad(r, "table times of signal %d do not increase", k);
                    goto fail;
                }
            s->data = t;
        }
    }

    /* joints and the constraint rows they give */
    const int64_t *joint_i = ints(r, "joint_i", 4 * (uint64_t)p->n_joints);
    if (!joint_i) goto fail;
    p->joints = calloc((size_t)p->n_joints + 1, sizeof *p->joints);
    if (!p->joints) goto memory;
    int rows = 0;
    for (int k = 0; k < p->n_joints; ++k) {
        fx_joint *j = &p->joints[k];
        if (!in_range(r, "joint kind", joint_i[4 * k], 0, 4) ||
            !in_range(r, "joint marker i", joint_i[4 * k + 1], 0, p->n_markers) ||
            !in_range(r, "joint marker j", joint_i[4 * k + 2], 0, p->n_markers) ||
            !in_range(r, "joint motion signal", joint_i[4 * k + 3], -1, p->n_signals))
            goto fail;
        j->kind = (int)joint_i[4 * k];
        j->marker_i = (int)joint_i[4 * k + 1];
        j->marker_j = (int)joint_i[4 * k + 2];
        j->motion = (int)joint_i[4 * k + 3];
        if (j->motion >= 0 && j->kind != FX_REVOLUTE && j->kind != FX_PRISMATIC) {
            bad(r, "joint %d has a prescribed motion but no single coordinate", k);
            goto fail;
        }
        j->first_row = rows;
        j->n_rows = joint_rows[j->kind] + (j->motion >= 0);
        rows += j->n_rows;
        p->markers[j->marker_i].dynamic = p->markers[j->marker_j].dynamic = 1;
        p->markers[j->marker_i].frame_columns |= fx_frame_columns(j, 1);
        p->markers[j->marker_j].frame_columns |= fx_frame_columns(j, 0);
    }
    p->n_rows = rows;
    if (p->n_active > rows) {
        bad(r, "more active rows than constraint rows: %lld", (long long)(p->n_active));
        goto fail;
    }
    if (p->n + p->n_active > MAX_UNKNOWNS) {
        bad(r, "more unknowns than the kernel's dense limit %lld", (long long)(MAX_UNKNOWNS));
        goto fail;
    }
    const int64_t *active = ints(r, "active_rows", (uint64_t)p->n_active);
    if (!active) goto fail;
    p->active_rows = calloc((size_t)p->n_active + 1, sizeof(int));
    if (!p->active_rows) goto memory;
    for (int k = 0; k < p->n_active; ++k) {
        if (!in_range(r, "active row", active[k], 0, rows)) goto fail;
        if (k && active[k] <= active[k - 1]) {
            bad(r, "active rows do not increase at item %d", k);
            goto fail;
        }
        p->active_rows[k] = (int)active[k];
    }

    /* loads */
    const int64_t *load_i = ints(r, "load_i", 4 * (uint64_t)p->n_loads);
    const double *load_f = floats(r, "load_f", 3 * (uint64_t)p->n_loads);
    if (!load_i || !load_f) goto fail;
    p->loads = calloc((size_t)p->n_loads + 1, sizeof *p->loads);
    if (!p->loads) goto memory;
    for (int k = 0; k < p->n_loads; ++k) {
        fx_load *l = &p->loads[k];
        if (!in_range(r, "load kind", load_i[4 * k], 0, 4) ||
            !in_range(r, "load marker i", load_i[4 * k + 1], 0, p->n_markers))
            goto fail;
        l->kind = (int)load_i[4 * k];
        int two = l->kind == FX_JOINT_MOTOR || l->kind == FX_SPRING_DAMPER;
        if (!in_range(r, "load marker j", load_i[4 * k + 2], two ? 0 : -1,
                      two ? p->n_markers : 0) ||
            !in_range(r, "load signal", load_i[4 * k + 3], l->kind == FX_SPRING_DAMPER ? -1 : 0,
                      l->kind == FX_SPRING_DAMPER ? 0 : p->n_signals))
            goto fail;
        l->marker_i = (int)load_i[4 * k + 1];
        l->marker_j = (int)load_i[4 * k + 2];
        l->signal = (int)load_i[4 * k + 3];
        l->data = load_f + 3 * k;
        p->markers[l->marker_i].dynamic = 1;
        if (two) p->markers[l->marker_j].dynamic = 1;
    }

    /* the forces that stress bodies at their interface nodes */
    if (p->stiffening) {
        const record *sp = find(r, "stress_i", T_I64, 0, 0);
        if (!sp) goto fail;
        if (sp->count % 6 || sp->count / 6 > (1 << 20)) {
            bad(r, "record stress_i holds %llu items, not 6 per point",
                (unsigned long long)sp->count);
            goto fail;
        }
        p->n_stress_points = (int)(sp->count / 6);
        const int64_t *si = ints(r, "stress_i", sp->count);
        if (!si) goto fail;
        uint64_t nh = 0;
        for (int k = 0; k < p->n_stress_points; ++k) {
            if (!in_range(r, "stress point body", si[6 * k], 0, p->n_bodies)) goto fail;
            uint64_t m = (uint64_t)p->bodies[si[6 * k]].n_modes;
            nh += 3 * m * m;
        }
        const double *H = floats(r, "stress_f", nh);
        if (!H) goto fail;
        p->stress_points = calloc((size_t)p->n_stress_points + 1, sizeof *p->stress_points);
        if (!p->stress_points) goto memory;
        for (int k = 0; k < p->n_stress_points; ++k) {
            const int64_t *v = si + 6 * k;
            fx_stress_point *pt = &p->stress_points[k];
            int m = p->bodies[v[0]].n_modes, ok = m > 0 && (v[5] == 1 || v[5] == -1);
            if (ok && v[1] == 1)
                ok = in_range(r, "stress point load", v[2], 0, p->n_loads) &&
                     p->loads[v[2]].kind == FX_FORCE && v[3] == -1 && v[4] == -1;
            else if (ok && v[1] == 0)
                for (int i = 0; i < 3 && ok; ++i)
                    ok = in_range(r, "stress point row", v[2 + i], -1, p->n_active);
            else
                ok = 0;
            if (!ok) {
                bad(r, "stress point %d is not a joint's reaction or a force on a flexible body",
                    k);
                goto fail;
            }
            pt->body = (int)v[0];
            pt->load = v[1] == 1 ? (int)v[2] : -1;
            for (int i = 0; i < 3; ++i) pt->rows[i] = v[1] == 0 ? (int)v[2 + i] : -1;
            pt->sign = (double)v[5];
            pt->H = H;
            H += 3 * (size_t)m * m;
        }
    }

    /* inputs, initial state, controller */
    p->input_start = floats(r, "input_start", (uint64_t)p->n_inputs);
    uint64_t q_size = 12 * (uint64_t)p->n_bodies + (uint64_t)p->n_modes_total;
    const double *initial = floats(r, "initial", q_size + (uint64_t)p->n);
    const int64_t *controller_i = ints(r, "controller_i", 2);
    const double *controller_f = floats(r, "controller_f", 5);
    if (!p->input_start || !initial || !controller_i || !controller_f) goto fail;
    p->q0 = initial;
    p->w0 = initial + q_size;
    if (p->has_controller) {
        if (!in_range(r, "controller sensor", controller_i[0], 0, p->n_sensors) ||
            !in_range(r, "controller output", controller_i[1], 0, p->n_inputs))
            goto fail;
        if (!(controller_f[3] > 0)) {
            bad(r, "controller period must be > 0");
            goto fail;
        }
    }
    p->controller_sensor = (int)controller_i[0];
    p->controller_output = (int)controller_i[1];
    p->kp = controller_f[0];
    p->ki = controller_f[1];
    p->kd = controller_f[2];
    p->period = controller_f[3];
    p->reference = controller_f[4];

    /* sensors */
    const int64_t *sensor_i = ints(r, "sensor_i", 5 * (uint64_t)p->n_sensors);
    if (!sensor_i) goto fail;
    nf = 0;
    for (int k = 0; k < p->n_sensors; ++k) {
        if (!in_range(r, "sensor data count", sensor_i[5 * k + 4], 0, 1 << 24)) goto fail;
        nf += (uint64_t)sensor_i[5 * k + 4];
    }
    const double *sensor_f = floats(r, "sensor_f", nf);
    if (!sensor_f) goto fail;
    p->sensors = calloc((size_t)p->n_sensors + 1, sizeof *p->sensors);
    if (!p->sensors) goto memory;
    for (int k = 0; k < p->n_sensors; ++k) {
        fx_sensor *s = &p->sensors[k];
        const int64_t *v = sensor_i + 5 * k;
        if (!in_range(r, "sensor kind", v[0], 0, 14)) goto fail;
        s->kind = (int)v[0];
        s->data = sensor_f;
        sensor_f += v[4];
        int ok = 1, need = 0, flexible = -1; /* flexible: the body of a foreshortening */
        switch (s->kind) {
        case FX_S_POSITION:
        case FX_S_VELOCITY:
        case FX_S_DISPLACEMENT:
        case FX_S_ACCELERATION:
            ok = in_range(r, "sensor marker", v[1], 0, p->n_markers) &&
                 in_range(r, "sensor component", v[2], 0, 3);
            need = s->kind == FX_S_DISPLACEMENT;
            if (ok && p->markers[v[1]].on_node) flexible = p->markers[v[1]].body;
            break;
        case FX_S_NODE_DISPLACEMENT:
        case FX_S_MODAL:
        case FX_S_BEAM_STRESS:
        case FX_S_SHELL_STRESS:
        case FX_S_SOLID_STRESS:
            ok = in_range(r, "sensor body", v[1], 0, p->n_bodies);
            if (!ok) break;
            int m = p->bodies[v[1]].n_modes;
            if (s->kind == FX_S_MODAL) ok = in_range(r, "sensor mode", v[2], 0, m);
            if (s->kind == FX_S_NODE_DISPLACEMENT) {
                ok = in_range(r, "sensor component", v[2], 0, 3);
                flexible = (int)v[1];
            }
            need = s->kind == FX_S_NODE_DISPLACEMENT ? m
                   : s->kind == FX_S_BEAM_STRESS     ? 6 * m
                   : s->kind == FX_S_SHELL_STRESS    ? 3 * m
                   : s->kind == FX_S_SOLID_STRESS    ? 6 * m
                                                     : 0;
            break;
        case FX_S_JOINT_ANGLE:
        case FX_S_JOINT_RATE:
            ok = in_range(r, "sensor marker i", v[1], 0, p->n_markers) &&
                 in_range(r, "sensor marker j", v[2], 0, p->n_markers);
            break;
        case FX_S_INPUT:
            ok = in_range(r, "sensor input", v[1], 0, p->n_inputs);
            break;
        case FX_S_ENERGY:
            ok = in_range(r, "energy component", v[2], 0, 4);
            break;
        case FX_S_REACTION:
            ok = in_range(r, "reaction row", v[1], 0, p->n_active);
            break;
        }
        if (!ok) goto fail;
        int quadratic = 0; /* the foreshortening H (3, m, m) follows the sensor's values */
        if (v[3]) {
            int m = flexible >= 0 ? p->bodies[flexible].n_modes : 0;
            int allowed = s->kind == FX_S_POSITION || s->kind == FX_S_DISPLACEMENT ||
                          s->kind == FX_S_NODE_DISPLACEMENT;
            if (!in_range(r, "sensor foreshortening flag", v[3], 0, 2) || !allowed || !m) {
                bad(r,
                    "sensor %d: a foreshortening needs a position or displacement sensor on "
                    "a flexible body's node",
                    k);
                goto fail;
            }
            quadratic = 3 * m * m;
        }
        if (v[4] != need + quadratic) {
            bad(r, "sensor %d carries the wrong number of values", k);
            goto fail;
        }
        s->H = quadratic ? s->data + need : NULL;
        s->a = (int)v[1];
        s->b = (int)v[2];
        s->c = (int)v[3];
    }

    /* names: inputs, then sensors */
    const record *names = find(r, "names", T_BYTES, 0, 0);
    if (!names) goto fail;
    char **all = split_names(r, names, p->n_inputs + p->n_sensors);
    if (!all) goto fail;
    p->input_names = all;
    p->sensor_names = all + p->n_inputs;
    *out = p;
    return FX_OK;
memory:
    snprintf(message, message_size, "out of memory reading the plant image");
    st = FX_ERROR_MEMORY;
fail:
    fx_plant_free(p);
    return st;
}

void fx_plant_free(fx_plant *p)
{
    if (!p) return;
    free(p->bodies);
    free(p->markers);
    free(p->joints);
    free(p->loads);
    free(p->stress_points);
    free(p->signals);
    free(p->sensors);
    free(p->active_rows);
    free(p->frame_rate_storage);
    free(p->packed_storage);
    free(p->input_names);
    free(p->blob);
    free(p);
}

int fx_plant_count(const fx_plant *p, int what)
{
    switch (what) {
    case FX_COUNT_INPUTS:
        return p->n_inputs;
    case FX_COUNT_SENSORS:
        return p->n_sensors;
    case FX_COUNT_COORDINATES:
        return p->n;
    case FX_COUNT_CONSTRAINTS:
        return p->n_active;
    case FX_COUNT_MODES:
        return p->n_modes_total;
    case FX_COUNT_POSITIONS:
        return 12 * p->n_bodies + p->n_modes_total;
    default:
        return -1;
    }
}

const char *fx_plant_name(const fx_plant *p, int what, int k)
{
    if (what == FX_COUNT_INPUTS && k >= 0 && k < p->n_inputs) return p->input_names[k];
    if (what == FX_COUNT_SENSORS && k >= 0 && k < p->n_sensors) return p->sensor_names[k];
    return NULL;
}
