/* manta FMU: get/set/free and (de)serialise the FMU state.
 *
 * The state is everything that evolves: phase, start time, tick counter, noise seed and switch
 * (the generator is counter-based: the counter is the tick), state vector, initial state,
 * set and latched inputs, published (held) outputs and parameters. Serialised bytes are
 * [header | scalars | values] in the host's native layout, checked against this FMU's GUID. */
#include <math.h>
#include <string.h>

#include "manta_fmu.h"

#define M(c) ((manta_instance *)(c))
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
        (h->s.initialized != 0 && h->s.initialized != 1) || h->s.n > (1ULL << 53)) {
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
static int check_values(manta_instance *m, const char *fn, const fmi2Byte *bytes) {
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
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    manta_instance *m = M(c);
    manta_snapshot *snap;
    /* Not in the error state: a snapshot of it could never be restored. */
    if (!manta_allowed(m, "fmi2GetFMUstate", MANTA_ANY_LIVE & ~MANTA_PHASE(MANTA_ERROR)))
        return fmi2Error;
    if (FMUstate == NULL) return fmi2Error;
    snap = (manta_snapshot *)*FMUstate;
    if (snap == NULL) {
        snap = (manta_snapshot *)manta_alloc(&m->cb, 1, snapshot_size(m->n_vals));
        if (snap == NULL) {
            manta_log(m, fmi2Error, "logStatusError", "fmi2GetFMUstate: out of memory.");
            return fmi2Error;
        }
    }
    fill_header(m, &snap->h);
    memcpy(snap->vals, m->vals, sizeof(double) * m->n_vals);
    *FMUstate = snap;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    manta_instance *m = M(c);
    const manta_snapshot *snap = (const manta_snapshot *)FMUstate;
    if (!manta_allowed(m, "fmi2SetFMUstate", MANTA_ANY_LIVE)) return fmi2Error;
    if (snap == NULL) {
        manta_log(m, fmi2Error, "logStatusError", "fmi2SetFMUstate: the state is NULL.");
        return fmi2Error;
    }
    if (!check_header(m, "fmi2SetFMUstate", &snap->h)) return fmi2Error;
    if (!check_values(m, "fmi2SetFMUstate", (const fmi2Byte *)snap->vals)) return fmi2Error;
    restore(m, &snap->h, snap->vals);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    manta_instance *m = M(c);
    if (m == NULL || FMUstate == NULL) return fmi2Error;
    manta_free(&m->cb, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    manta_instance *m = M(c);
    (void)FMUstate;
    if (m == NULL || size == NULL) return fmi2Error;
    *size = sizeof(manta_state_header) + sizeof(double) * m->n_vals;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    manta_instance *m = M(c);
    const manta_snapshot *snap = (const manta_snapshot *)FMUstate;
    size_t need;
    if (m == NULL || snap == NULL || serializedState == NULL) return fmi2Error;
    need = sizeof(manta_state_header) + sizeof(double) * m->n_vals;
    if (size < need) {
        manta_log(m, fmi2Error, "logStatusError",
                  "fmi2SerializeFMUstate: buffer of %lu bytes is too small; "
                  "fmi2SerializedFMUstateSize says %lu.", (unsigned long)size,
                  (unsigned long)need);
        return fmi2Error;
    }
    memcpy(serializedState, &snap->h, sizeof(manta_state_header));
    memcpy(serializedState + sizeof(manta_state_header), snap->vals, sizeof(double) * m->n_vals);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    manta_instance *m = M(c);
    manta_state_header h;
    manta_snapshot *snap;
    size_t need;
    if (m == NULL || serializedState == NULL || FMUstate == NULL) return fmi2Error;
    need = sizeof(manta_state_header) + sizeof(double) * m->n_vals;
    if (size != need) {
        manta_log(m, fmi2Error, "logStatusError",
                  "fmi2DeSerializeFMUstate: got %lu bytes, a state of this FMU has %lu.",
                  (unsigned long)size, (unsigned long)need);
        return fmi2Error;
    }
    memcpy(&h, serializedState, sizeof h);
    if (!check_header(m, "fmi2DeSerializeFMUstate", &h)) return fmi2Error;
    if (!check_values(m, "fmi2DeSerializeFMUstate", serializedState + sizeof h))
        return fmi2Error;
    snap = (manta_snapshot *)manta_alloc(&m->cb, 1, snapshot_size(m->n_vals));
    if (snap == NULL) return fmi2Error;
    snap->h = h;
    memcpy(snap->vals, serializedState + sizeof h, sizeof(double) * m->n_vals);
    *FMUstate = snap;
    return fmi2OK;
}
