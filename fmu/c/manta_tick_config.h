/* Included by the generated manta_tick.c (before any of its code) and by manta_fmu.h: how the
 * FMU's internal symbols are kept apart from every other FMU's and from the host's.
 *
 * Shared library (the default): casadi's functions and the wrapper's helpers are hidden, so
 * only the fmi2* entry points are exported and two FMUs (or a host defining its own
 * `manta_step`) never bind to each other.
 *
 * Static link: compile the sources with the standard `-DFMI2_FUNCTION_PREFIX=<id>_` (FMI 3:
 * FMI3_FUNCTION_PREFIX). The FMI headers then name the entry points `<id>_fmi2DoStep` etc., and
 * the macros below give every other external symbol the same prefix (`<id>_manta_log`,
 * `<id>_manta_step`, `<id>_tick_sq`), so several manta FMUs link into one program.
 * A new casadi function added to manta_tick.c needs its names in the list below;
 * tests/fmu/test_build_static_link.py fails on any unprefixed external symbol. */
#ifndef MANTA_TICK_CONFIG_H
#define MANTA_TICK_CONFIG_H

#if defined(__GNUC__) && !defined(_WIN32)
#define CASADI_SYMBOL_EXPORT __attribute__((visibility("hidden")))
#else
#define CASADI_SYMBOL_EXPORT
#endif

#if defined(FMI3_FUNCTION_PREFIX)
#define MANTA_SYMBOL_PREFIX FMI3_FUNCTION_PREFIX
#elif defined(FMI2_FUNCTION_PREFIX)
#define MANTA_SYMBOL_PREFIX FMI2_FUNCTION_PREFIX
#endif

#ifdef MANTA_SYMBOL_PREFIX
#define MANTA_CAT_(a, b) a##b
#define MANTA_CAT(a, b) MANTA_CAT_(a, b)
#define MANTA_PREFIXED(name) MANTA_CAT(MANTA_SYMBOL_PREFIX, name)

/* casadi's own helpers (casadi_sq, casadi_f0, ...), some of them external, are named by the
 * generated file's CASADI_PREFIX: manta_tick__ in manta_tick.c, manta_dtick__ in
 * manta_tick_derivatives.c. It is expanded only where they are used, after this header, so it
 * can be redefined here; which file this is, is read from the old definition through a probe
 * (CASADI_PREFIX(MANTA_PROBE) expands to a macro named after the file's prefix), so the two
 * files' helpers stay apart: <id>_tick_sq, <id>_dtick_sq. */
#ifdef CASADI_PREFIX
#define manta_tick__MANTA_PROBE 1
#define manta_dtick__MANTA_PROBE 2
#define manta_metick__MANTA_PROBE 3
#if CASADI_PREFIX(MANTA_PROBE) == 2
#define MANTA_CASADI_FILE dtick_
#elif CASADI_PREFIX(MANTA_PROBE) == 3
#define MANTA_CASADI_FILE metick_
#else
#define MANTA_CASADI_FILE tick_
#endif
#undef CASADI_PREFIX
#define CASADI_PREFIX(ID) MANTA_PREFIXED(MANTA_CAT(MANTA_CASADI_FILE, ID))
#endif

/* casadi's external functions: the build information, then each generated function F
 * (manta_step, manta_outputs, and the derivatives manta_outputs_fwd, manta_outputs_adj)
 * with its 13 companions F_checkout .. F_work_bytes. */
#define manta_tick__casadi_version MANTA_PREFIXED(manta_tick__casadi_version)
#define manta_tick__casadi_int_size MANTA_PREFIXED(manta_tick__casadi_int_size)
#define manta_tick__casadi_real_size MANTA_PREFIXED(manta_tick__casadi_real_size)
#define manta_dtick__casadi_version MANTA_PREFIXED(manta_dtick__casadi_version)
#define manta_dtick__casadi_int_size MANTA_PREFIXED(manta_dtick__casadi_int_size)
#define manta_dtick__casadi_real_size MANTA_PREFIXED(manta_dtick__casadi_real_size)
#define manta_step MANTA_PREFIXED(manta_step)
#define manta_step_direct MANTA_PREFIXED(manta_step_direct)
#define manta_step_checkout MANTA_PREFIXED(manta_step_checkout)
#define manta_step_release MANTA_PREFIXED(manta_step_release)
#define manta_step_incref MANTA_PREFIXED(manta_step_incref)
#define manta_step_decref MANTA_PREFIXED(manta_step_decref)
#define manta_step_n_in MANTA_PREFIXED(manta_step_n_in)
#define manta_step_n_out MANTA_PREFIXED(manta_step_n_out)
#define manta_step_default_in MANTA_PREFIXED(manta_step_default_in)
#define manta_step_name_in MANTA_PREFIXED(manta_step_name_in)
#define manta_step_name_out MANTA_PREFIXED(manta_step_name_out)
#define manta_step_sparsity_in MANTA_PREFIXED(manta_step_sparsity_in)
#define manta_step_sparsity_out MANTA_PREFIXED(manta_step_sparsity_out)
#define manta_step_work MANTA_PREFIXED(manta_step_work)
#define manta_step_work_bytes MANTA_PREFIXED(manta_step_work_bytes)
#define manta_outputs MANTA_PREFIXED(manta_outputs)
#define manta_outputs_checkout MANTA_PREFIXED(manta_outputs_checkout)
#define manta_outputs_release MANTA_PREFIXED(manta_outputs_release)
#define manta_outputs_incref MANTA_PREFIXED(manta_outputs_incref)
#define manta_outputs_decref MANTA_PREFIXED(manta_outputs_decref)
#define manta_outputs_n_in MANTA_PREFIXED(manta_outputs_n_in)
#define manta_outputs_n_out MANTA_PREFIXED(manta_outputs_n_out)
#define manta_outputs_default_in MANTA_PREFIXED(manta_outputs_default_in)
#define manta_outputs_name_in MANTA_PREFIXED(manta_outputs_name_in)
#define manta_outputs_name_out MANTA_PREFIXED(manta_outputs_name_out)
#define manta_outputs_sparsity_in MANTA_PREFIXED(manta_outputs_sparsity_in)
#define manta_outputs_sparsity_out MANTA_PREFIXED(manta_outputs_sparsity_out)
#define manta_outputs_work MANTA_PREFIXED(manta_outputs_work)
#define manta_outputs_work_bytes MANTA_PREFIXED(manta_outputs_work_bytes)
#define manta_outputs_fwd MANTA_PREFIXED(manta_outputs_fwd)
#define manta_outputs_fwd_checkout MANTA_PREFIXED(manta_outputs_fwd_checkout)
#define manta_outputs_fwd_release MANTA_PREFIXED(manta_outputs_fwd_release)
#define manta_outputs_fwd_incref MANTA_PREFIXED(manta_outputs_fwd_incref)
#define manta_outputs_fwd_decref MANTA_PREFIXED(manta_outputs_fwd_decref)
#define manta_outputs_fwd_n_in MANTA_PREFIXED(manta_outputs_fwd_n_in)
#define manta_outputs_fwd_n_out MANTA_PREFIXED(manta_outputs_fwd_n_out)
#define manta_outputs_fwd_default_in MANTA_PREFIXED(manta_outputs_fwd_default_in)
#define manta_outputs_fwd_name_in MANTA_PREFIXED(manta_outputs_fwd_name_in)
#define manta_outputs_fwd_name_out MANTA_PREFIXED(manta_outputs_fwd_name_out)
#define manta_outputs_fwd_sparsity_in MANTA_PREFIXED(manta_outputs_fwd_sparsity_in)
#define manta_outputs_fwd_sparsity_out MANTA_PREFIXED(manta_outputs_fwd_sparsity_out)
#define manta_outputs_fwd_work MANTA_PREFIXED(manta_outputs_fwd_work)
#define manta_outputs_fwd_work_bytes MANTA_PREFIXED(manta_outputs_fwd_work_bytes)
#define manta_outputs_adj MANTA_PREFIXED(manta_outputs_adj)
#define manta_outputs_adj_checkout MANTA_PREFIXED(manta_outputs_adj_checkout)
#define manta_outputs_adj_release MANTA_PREFIXED(manta_outputs_adj_release)
#define manta_outputs_adj_incref MANTA_PREFIXED(manta_outputs_adj_incref)
#define manta_outputs_adj_decref MANTA_PREFIXED(manta_outputs_adj_decref)
#define manta_outputs_adj_n_in MANTA_PREFIXED(manta_outputs_adj_n_in)
#define manta_outputs_adj_n_out MANTA_PREFIXED(manta_outputs_adj_n_out)
#define manta_outputs_adj_default_in MANTA_PREFIXED(manta_outputs_adj_default_in)
#define manta_outputs_adj_name_in MANTA_PREFIXED(manta_outputs_adj_name_in)
#define manta_outputs_adj_name_out MANTA_PREFIXED(manta_outputs_adj_name_out)
#define manta_outputs_adj_sparsity_in MANTA_PREFIXED(manta_outputs_adj_sparsity_in)
#define manta_outputs_adj_sparsity_out MANTA_PREFIXED(manta_outputs_adj_sparsity_out)
#define manta_outputs_adj_work MANTA_PREFIXED(manta_outputs_adj_work)
#define manta_outputs_adj_work_bytes MANTA_PREFIXED(manta_outputs_adj_work_bytes)
/* model exchange: manta_me_tick.c (prefix manta_metick_) */
#define manta_metick__casadi_version MANTA_PREFIXED(manta_metick__casadi_version)
#define manta_metick__casadi_int_size MANTA_PREFIXED(manta_metick__casadi_int_size)
#define manta_metick__casadi_real_size MANTA_PREFIXED(manta_metick__casadi_real_size)
#define manta_dynamics MANTA_PREFIXED(manta_dynamics)
#define manta_dynamics_checkout MANTA_PREFIXED(manta_dynamics_checkout)
#define manta_dynamics_release MANTA_PREFIXED(manta_dynamics_release)
#define manta_dynamics_incref MANTA_PREFIXED(manta_dynamics_incref)
#define manta_dynamics_decref MANTA_PREFIXED(manta_dynamics_decref)
#define manta_dynamics_n_in MANTA_PREFIXED(manta_dynamics_n_in)
#define manta_dynamics_n_out MANTA_PREFIXED(manta_dynamics_n_out)
#define manta_dynamics_default_in MANTA_PREFIXED(manta_dynamics_default_in)
#define manta_dynamics_name_in MANTA_PREFIXED(manta_dynamics_name_in)
#define manta_dynamics_name_out MANTA_PREFIXED(manta_dynamics_name_out)
#define manta_dynamics_sparsity_in MANTA_PREFIXED(manta_dynamics_sparsity_in)
#define manta_dynamics_sparsity_out MANTA_PREFIXED(manta_dynamics_sparsity_out)
#define manta_dynamics_work MANTA_PREFIXED(manta_dynamics_work)
#define manta_dynamics_work_bytes MANTA_PREFIXED(manta_dynamics_work_bytes)
#define manta_dynamics_fwd MANTA_PREFIXED(manta_dynamics_fwd)
#define manta_dynamics_fwd_checkout MANTA_PREFIXED(manta_dynamics_fwd_checkout)
#define manta_dynamics_fwd_release MANTA_PREFIXED(manta_dynamics_fwd_release)
#define manta_dynamics_fwd_incref MANTA_PREFIXED(manta_dynamics_fwd_incref)
#define manta_dynamics_fwd_decref MANTA_PREFIXED(manta_dynamics_fwd_decref)
#define manta_dynamics_fwd_n_in MANTA_PREFIXED(manta_dynamics_fwd_n_in)
#define manta_dynamics_fwd_n_out MANTA_PREFIXED(manta_dynamics_fwd_n_out)
#define manta_dynamics_fwd_default_in MANTA_PREFIXED(manta_dynamics_fwd_default_in)
#define manta_dynamics_fwd_name_in MANTA_PREFIXED(manta_dynamics_fwd_name_in)
#define manta_dynamics_fwd_name_out MANTA_PREFIXED(manta_dynamics_fwd_name_out)
#define manta_dynamics_fwd_sparsity_in MANTA_PREFIXED(manta_dynamics_fwd_sparsity_in)
#define manta_dynamics_fwd_sparsity_out MANTA_PREFIXED(manta_dynamics_fwd_sparsity_out)
#define manta_dynamics_fwd_work MANTA_PREFIXED(manta_dynamics_fwd_work)
#define manta_dynamics_fwd_work_bytes MANTA_PREFIXED(manta_dynamics_fwd_work_bytes)
#define manta_xdot MANTA_PREFIXED(manta_xdot)
#define manta_xdot_checkout MANTA_PREFIXED(manta_xdot_checkout)
#define manta_xdot_release MANTA_PREFIXED(manta_xdot_release)
#define manta_xdot_incref MANTA_PREFIXED(manta_xdot_incref)
#define manta_xdot_decref MANTA_PREFIXED(manta_xdot_decref)
#define manta_xdot_n_in MANTA_PREFIXED(manta_xdot_n_in)
#define manta_xdot_n_out MANTA_PREFIXED(manta_xdot_n_out)
#define manta_xdot_default_in MANTA_PREFIXED(manta_xdot_default_in)
#define manta_xdot_name_in MANTA_PREFIXED(manta_xdot_name_in)
#define manta_xdot_name_out MANTA_PREFIXED(manta_xdot_name_out)
#define manta_xdot_sparsity_in MANTA_PREFIXED(manta_xdot_sparsity_in)
#define manta_xdot_sparsity_out MANTA_PREFIXED(manta_xdot_sparsity_out)
#define manta_xdot_work MANTA_PREFIXED(manta_xdot_work)
#define manta_xdot_work_bytes MANTA_PREFIXED(manta_xdot_work_bytes)
#endif

#endif
