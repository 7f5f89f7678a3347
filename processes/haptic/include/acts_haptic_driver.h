/*
 * acts_haptic_driver.h - C ABI of an acts haptic device plugin, version 1.
 *
 * A plugin is a shared library (e.g. a thin wrapper around OpenHaptics HD or the Force
 * Dimension dhd/drd SDK) that acts loads at run time, so a vendor device can be used without
 * rebuilding acts. It exports one symbol:
 *
 *     const acts_haptic_driver_t *acts_haptic_driver_v1(void);
 *
 * Each call creates one device instance and returns its function table, or NULL on failure.
 * The table (and its opaque `handle`) stays valid until the host calls `destroy(handle)`,
 * exactly once, as the last call on that instance. The host checks `abi_version` ==
 * ACTS_HAPTIC_ABI_VERSION and `struct_size` >= sizeof(acts_haptic_driver_t) before it reads
 * anything else, and refuses a table with a NULL function pointer. A future incompatible ABI
 * gets a new symbol (acts_haptic_driver_v2); a plugin may export both.
 *
 * Calling sequence: info at any time; open; then once per cycle (1 kHz) read followed by
 * write_force; close; open again is allowed (reconnect); destroy. All calls on one instance
 * come from one thread at a time (except the optional acts_haptic_force_off below). read,
 * write_force and info must not block for longer than a fraction of a cycle and must not
 * allocate; they must not unwind (C++ exceptions, Rust panics) across this boundary.
 *
 * Device safety: a sample whose timestamp_ns has not advanced for more than haptic.frozen_ms
 * (3 ms) or went backwards is refused (zero command, zero force). In realtime sessions, also a
 * read taking longer than haptic.read_budget_ms (0.5 ms), and if the loop completes no cycle
 * for haptic.watchdog_ms (1.5 ms) a watchdog thread switches the force off through
 * acts_haptic_force_off (below), without waiting for the stuck call.
 *
 * Units and frames: SI. Positions (m) of the tool tip from the centre of the workspace,
 * velocities (m/s) and forces (N, applied to the tip) along the DEVICE's own axes; acts maps
 * them to the world with its configuration. The plugin applies gravity compensation itself
 * and saturates forces at max_force.
 *
 * Return codes: ACTS_HAPTIC_OK (0) on success, a negative ACTS_HAPTIC_ERR_* otherwise; any
 * other negative value is passed on as a vendor error code.
 */
#ifndef ACTS_HAPTIC_DRIVER_H
#define ACTS_HAPTIC_DRIVER_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ACTS_HAPTIC_ABI_VERSION 1u

/* Name of the entry symbol, for dlsym. */
#define ACTS_HAPTIC_ENTRY_SYMBOL "acts_haptic_driver_v1"

/* Capacity of acts_haptic_info_t.name, including the terminating NUL. */
#define ACTS_HAPTIC_NAME_LEN 64

/* Return codes. */
#define ACTS_HAPTIC_OK 0
#define ACTS_HAPTIC_ERR_NOT_OPEN (-1)     /* read/write_force/close before open */
#define ACTS_HAPTIC_ERR_DISCONNECTED (-2) /* device unplugged or not answering */
#define ACTS_HAPTIC_ERR_INVALID (-3)      /* NULL pointer, non-finite force, bad open args */

/* acts_haptic_state_t.status flags. read must set ACTS_HAPTIC_STATUS_CONNECTED on every good
 * sample: acts treats a sample without it as a disconnect (zero command, zero force). */
#define ACTS_HAPTIC_STATUS_CONNECTED (1u << 0)     /* the device answers */
#define ACTS_HAPTIC_STATUS_FORCE_ENABLED (1u << 1) /* forces are being rendered */
#define ACTS_HAPTIC_STATUS_ERROR (1u << 2)         /* a device error is pending */
#define ACTS_HAPTIC_STATUS_SAFETY (1u << 3)        /* the device's own protection cut forces */
#define ACTS_HAPTIC_STATUS_OVERHEAT (1u << 4)      /* motor thermal protection cut forces */

/* acts_haptic_state_t.buttons: bit i is button i+1. acts uses button 1 = "shrink" (raise the
 * cable elevations), button 2 = "open", button 3 = toggle translation/rotation. */
#define ACTS_HAPTIC_BUTTON_1 (1u << 0)
#define ACTS_HAPTIC_BUTTON_2 (1u << 1)
#define ACTS_HAPTIC_BUTTON_3 (1u << 2)

/* One sample of the tool tip (64 bytes). */
typedef struct acts_haptic_state {
    double position[3];    /* m, device frame */
    double velocity[3];    /* m/s, device frame */
    uint64_t timestamp_ns; /* device's monotonic clock at the sample (advances with each
                              servo tick); 0 if unknown (then not checked) */
    uint32_t buttons;      /* ACTS_HAPTIC_BUTTON_* bit mask */
    uint32_t status;       /* ACTS_HAPTIC_STATUS_* flags */
} acts_haptic_state_t;

/* Static description of the device (112 bytes). */
typedef struct acts_haptic_info {
    char name[ACTS_HAPTIC_NAME_LEN]; /* NUL-terminated UTF-8 */
    uint32_t actuated_axes;          /* 3 (translations) or 6 (and rotations) */
    uint32_t reserved;               /* 0 */
    double workspace_half_extents[3]; /* m: usable box around the centre, device frame */
    double max_force;                 /* N: peak force the device renders */
    double max_stiffness;             /* N/m: highest stiffness it renders stably */
} acts_haptic_info_t;

/* The function table of one device instance (64 bytes on LP64). */
typedef struct acts_haptic_driver {
    uint32_t abi_version; /* ACTS_HAPTIC_ABI_VERSION */
    uint32_t struct_size; /* sizeof(acts_haptic_driver_t) */
    void *handle;         /* opaque instance pointer, passed back to every function */

    /* Connects to the device and enables forces. `args` is a NUL-terminated,
     * plugin-defined configuration string (e.g. a device name or serial number), or NULL. */
    int32_t (*open)(void *handle, const char *args);
    /* Sets the force to zero and disconnects. */
    int32_t (*close)(void *handle);
    /* Fills `state` with the latest sample. */
    int32_t (*read)(void *handle, acts_haptic_state_t *state);
    /* Renders force[3] (N, device frame) until the next call. */
    int32_t (*write_force)(void *handle, const double force[3]);
    /* Fills `info`. Valid before open. */
    int32_t (*info)(void *handle, acts_haptic_info_t *info);
    /* Releases the instance (closing it first if needed). */
    void (*destroy)(void *handle);
} acts_haptic_driver_t;

/* The entry point every plugin exports. */
const acts_haptic_driver_t *acts_haptic_driver_v1(void);

/* Optional export, looked up by name: the force cutoff of acts's device watchdog.
 *
 * acts calls it with off = 1 from its watchdog thread when the haptic loop has stalled (a read
 * or write_force stuck in the device, say): render zero force at once and keep it zero,
 * whatever write_force asks, until it is called with off = 0 (from the loop thread, after acts
 * has written a zero force). It may come at any time before destroy, more than once, and
 * concurrently with any other call on the instance, including a blocked read: it must not wait
 * for those calls (take no lock they may hold), block or allocate. E.g. set an atomic flag
 * that the plugin's servo thread or callback checks before it applies a force (an OpenHaptics
 * scheduler callback), or call an SDK force disable that is safe from another thread. While
 * forces are off, read should clear ACTS_HAPTIC_STATUS_FORCE_ENABLED.
 *
 * Without this export acts warns at open: its watchdog still refuses the cycle after a stall,
 * but the last force stays until the stuck call returns. The device's own watchdog (e.g. Force
 * Dimension's dhdSetWatchdog) is the backstop when the whole process dies or stops. */
#define ACTS_HAPTIC_FORCE_OFF_SYMBOL "acts_haptic_force_off"
void acts_haptic_force_off(void *handle, int32_t off);

#ifdef __cplusplus
}
#endif

#endif /* ACTS_HAPTIC_DRIVER_H */
