/* manta FMU: get/set/free and (de)serialise the FMU state.
 *
 * The state is everything that evolves: phase, start time, tick counter, noise seed and switch
 * (the generator is counter-based: the counter is the tick), state vector, initial state,
 * set and latched inputs, published (held) outputs and parameters. Serialised bytes are
 * [header | scalars | values] in the host's native layout, checked against this FMU's GUID. */
#include <math.h>
#include <string.h>

#include "manta_api.h"

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility push(hidden)
#endif

#define MANTA_STATE_MAGIC "MANTAFS1"

typedef struct {
    char magic[8];
    char guid[64];
    uint64_t n_vals;
    manta_scalars s;
} manta_state_header;

typedef struct {
    manta_state_header h;
    double vals[1];
} manta_snapshot;

static size_t snapshot_size(size_t n_vals) {
    return sizeof(manta_state_header) + sizeof(double) * (n_vals ? n_vals : 1);
}

static void fill_header(manta_instance *m, manta_state_header *h) {
    memset(h, 0, sizeof *h);
    memcpy(h->magic, MANTA_STATE_MAGIC, 8);
    strncpy(h->guid, manta_model_info.guid, sizeof h->guid - 1);
    h->n_vals = (uint64_t)m->n_vals;
    h->s = m->s;
}

static int check_header(manta_instance *m, const char *fn, const manta_state_header *h) {
    if (memcmp(h->magic, MANTA_STATE_MAGIC, 8) != 0 ||
        strncmp(h->guid, manta_model_info.guid, sizeof h->guid) != 0 ||
        h->n_vals != (uint64_t)m->n_vals) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: the state was not made by this FMU (GUID %s); restore only states taken "
                  "from the same FMU.", fn, manta_model_info.guid);
        return 0;
    }
    if (h->s.phase == MANTA_ERROR || h->s.phase < 0 || h->s.phase > MANTA_ERROR) {
        manta_log(m, fmi2Error, "logStatusError", "%s: the state holds an invalid phase %d.", fn,
                  (int)h->s.phase);
        return 0;
    }
    if (!isfinite(h->s.t0) || (h->s.noise_enabled != 0 && h->s.noise_enabled != 1) ||
        (h->s.initialized != 0 && h->s.initialized != 1) || h->s.n > (1ULL << 53) ||
        h->s.kind != m->s.kind || !isfinite(h->s.t_me)) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: the state is corrupt (start time %g, tick %llu, flags %d/%d); restore a "
                  "state this FMU serialised.", fn, h->s.t0, (unsigned long long)h->s.n,
                  (int)h->s.noise_enabled, (int)h->s.initialized);
        return 0;
    }
    return 1;
}

/* Every value of a state must be finite (the FMU never holds anything else); `bytes` need not
 * be aligned for doubles. */
static int check_values(manta_instance *m, const char *fn, const unsigned char *bytes) {
    size_t i;
    double v;
    for (i = 0; i < m->n_vals; ++i) {
        memcpy(&v, bytes + i * sizeof v, sizeof v);
        if (!isfinite(v)) {
            manta_log(m, fmi2Error, "logStatusError",
                      "%s: the state is corrupt (value %lu is %g); restore a state this FMU "
                      "serialised.", fn, (unsigned long)i, v);
            return 0;
        }
    }
    return 1;
}

static void restore(manta_instance *m, const manta_state_header *h, const double *vals) {
    m->s = h->s;
    memcpy(m->vals, vals, sizeof(double) * m->n_vals);
    manta_me_values_changed(m, 1);
}

fmi2Status manta_get_state(manta_instance *m, const char *fn, void **state) {
    manta_snapshot *snap;
    /* Not in the error state: a snapshot of it could never be restored. */
    if (!manta_allowed(m, fn, MANTA_ANY_LIVE & ~MANTA_PHASE(MANTA_ERROR))) return fmi2Error;
    if (state == NULL) return fmi2Error;
    snap = (manta_snapshot *)*state;
    if (snap == NULL) {
        snap = (manta_snapshot *)manta_alloc(&m->cb, 1, snapshot_size(m->n_vals));
        if (snap == NULL) {
            manta_log(m, fmi2Error, "logStatusError", "%s: out of memory.", fn);
            return fmi2Error;
        }
    }
    fill_header(m, &snap->h);
    memcpy(snap->vals, m->vals, sizeof(double) * m->n_vals);
    *state = snap;
    return fmi2OK;
}

fmi2Status manta_set_state(manta_instance *m, const char *fn, const void *state) {
    const manta_snapshot *snap = (const manta_snapshot *)state;
    if (!manta_allowed(m, fn, MANTA_ANY_LIVE)) return fmi2Error;
    if (snap == NULL) {
        manta_log(m, fmi2Error, "logStatusError", "%s: the state is NULL.", fn);
        return fmi2Error;
    }
    if (!check_header(m, fn, &snap->h)) return fmi2Error;
    if (!check_values(m, fn, (const unsigned char *)snap->vals)) return fmi2Error;
    restore(m, &snap->h, snap->vals);
    return fmi2OK;
}

fmi2Status manta_free_state(manta_instance *m, void **state) {
    if (m == NULL || state == NULL) return fmi2Error;
    manta_free(&m->cb, *state);
    *state = NULL;
    return fmi2OK;
}

size_t manta_serialized_size(const manta_instance *m) {
    return sizeof(manta_state_header) + sizeof(double) * m->n_vals;
}

fmi2Status manta_serialize(manta_instance *m, const char *fn, const void *state,
                           unsigned char *bytes, size_t size) {
    const manta_snapshot *snap = (const manta_snapshot *)state;
    size_t need;
    if (m == NULL || snap == NULL || bytes == NULL) return fmi2Error;
    need = manta_serialized_size(m);
    if (size < need) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: buffer of %lu bytes is too small; %s says %lu.", fn, (unsigned long)size,
                  manta_api_info.state_size, (unsigned long)need);
        return fmi2Error;
    }
    memcpy(bytes, &snap->h, sizeof(manta_state_header));
    memcpy(bytes + sizeof(manta_state_header), snap->vals, sizeof(double) * m->n_vals);
    return fmi2OK;
}

fmi2Status manta_deserialize(manta_instance *m, const char *fn, const unsigned char *bytes,
                             size_t size, void **state) {
    manta_state_header h;
    manta_snapshot *snap;
    size_t need;
    if (m == NULL || bytes == NULL || state == NULL) return fmi2Error;
    need = manta_serialized_size(m);
    if (size != need) {
        manta_log(m, fmi2Error, "logStatusError", "%s: got %lu bytes, a state of this FMU has %lu.",
                  fn, (unsigned long)size, (unsigned long)need);
        return fmi2Error;
    }
    memcpy(&h, bytes, sizeof h);
    if (!check_header(m, fn, &h)) return fmi2Error;
    if (!check_values(m, fn, bytes + sizeof h)) return fmi2Error;
    snap = (manta_snapshot *)manta_alloc(&m->cb, 1, snapshot_size(m->n_vals));
    if (snap == NULL) return fmi2Error;
    snap->h = h;
    memcpy(snap->vals, bytes + sizeof h, sizeof(double) * m->n_vals);
    *state = snap;
    return fmi2OK;
}

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif
