/* Included by the generated manta_tick.c: keeps casadi's functions out of the FMU's exported
 * symbols, so two FMUs (or a host defining its own `manta_step`) never bind to each other. */
#ifndef MANTA_TICK_CONFIG_H
#define MANTA_TICK_CONFIG_H
#if defined(__GNUC__) && !defined(_WIN32)
#define CASADI_SYMBOL_EXPORT __attribute__((visibility("hidden")))
#else
#define CASADI_SYMBOL_EXPORT
#endif
#endif
