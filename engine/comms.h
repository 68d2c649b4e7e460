/* SPDX-License-Identifier: MIT
 * comms.h — message-level communication links (seed 000 blocks MM-2, MM-3, MM-4-13 and
 * eqs. 2.37–2.38): every message between levels arrives later than it was sent, after
 *
 *     t_arrive = t_tx + 8·bytes / bitrate + range / c + processing,
 *
 * or not at all. c is the sound speed for the acoustic link and effectively infinite
 * for radio; the loss probability rises with range, from loss_near at zero range to
 * loss_far at max_range, beyond which nothing gets through. An acoustic modem is half
 * duplex: it cannot hear while it talks, so a message arriving while the receiver
 * transmits is lost; a time-division slot schedule (node i talks in slot i mod n_slots
 * of each cycle) keeps the group from talking over itself. The radio link works only
 * between nodes at the surface; the RHAB buoy is a node like the others.
 *
 * One com_net models one link among up to COM_MAX_NODES nodes. It is advanced by the
 * caller's clock (com_step), holds a bounded transmit queue per node and a bounded
 * set of messages in flight, and never allocates; it is deterministic for a seed.
 *
 * Ownership: plain structs in caller storage. */
#ifndef SHOAL_ENGINE_COMMS_H
#define SHOAL_ENGINE_COMMS_H

#include <stdint.h>

#include "rng.h"
#include "shl.h"

#define COM_MAX_NODES 20
#define COM_MAX_PAYLOAD 64
#define COM_QUEUE 16     /* per node, waiting to transmit */
#define COM_IN_FLIGHT 256
#define COM_INBOX 32     /* per node, delivered and not yet read */
#define COM_BROADCAST (-1)
#define COM_SLOT_S 4.0   /* the group's acoustic TDMA slot (grp_def_default; commsplan.h) */

typedef enum com_kind { COM_ACOUSTIC = 0, COM_RADIO, COM_RHAB } com_kind;

typedef struct com_def {
    com_kind kind;
    double bitrate_bps;
    double max_range_m;
    double processing_s;     /* modem latency added to each message */
    double sound_speed_mps;  /* acoustic propagation; ignored for radio */
    double loss_near, loss_far; /* loss probability at zero and at max range */
    int half_duplex;
    double slot_s;           /* 0: no schedule, talk whenever the modem is free */
    int n_slots;
    int surface_only;        /* radio: both ends must be at the surface */
    uint64_t seed;
} com_def;

typedef struct com_msg {
    int src, dst;            /* dst COM_BROADCAST: every other node */
    int type;                /* the caller's message type */
    int bytes;
    double t_queued, t_tx, t_arrive; /* s */
    uint8_t payload[COM_MAX_PAYLOAD];
} com_msg;

/* Per addressed receiver (a broadcast heard by five is five paths). A broadcast does not
 * address an absent node (com_set_absent: a vehicle on deck or recovered), so it is
 * counted in unaddressed and not as lost; a message addressed to an absent or blacked-out
 * node is lost_blackout. */
typedef struct com_stats {
    long queued, sent, delivered, lost_range, lost_noise, lost_duplex, lost_blackout, dropped_queue;
    long unaddressed;
} com_stats;

typedef struct com_net {
    com_def def;
    int n;
    rng rng;
    com_msg queue[COM_MAX_NODES][COM_QUEUE];
    int q_len[COM_MAX_NODES];
    double tx_start[COM_MAX_NODES];   /* start of the node's latest transmission */
    double busy_until[COM_MAX_NODES]; /* and its end */
    int blackout[COM_MAX_NODES];
    int absent[COM_MAX_NODES];        /* out of the net: neither talks nor is broadcast to */
    com_msg flight[COM_IN_FLIGHT];    /* one entry per receiver */
    int n_flight;
    com_msg inbox[COM_MAX_NODES][COM_INBOX];
    int in_len[COM_MAX_NODES];
    com_stats stats;
} com_net;

/** Sensible defaults: an acoustic modem at 1000 bit/s, 3 km range, 0.3 s processing,
 *  1500 m/s, 2 % loss near rising to 50 % at range, half duplex, no schedule. */
com_def com_def_acoustic(void);

/** Radio at the surface: 9600 bit/s, 10 km, 0.05 s, 1 % loss rising to 20 %. */
com_def com_def_radio(void);

/** Validates def and prepares a link among n nodes. */
shl_code com_init(com_net *c, const com_def *def, int n, shl_err *e);

/** Queues a message from src at time t. SHL_EFULL-like SHL_ERANGE when src's queue is
 *  full (the message is dropped and counted), SHL_EINVAL for bad arguments. */
shl_code com_send(com_net *c, int src, int dst, int type, const void *payload, int bytes,
                  double t, shl_err *e);

/** Advances the link to time t: starts transmissions whose slot has come, decides
 *  losses, and moves arrived messages to the receivers' inboxes. pos[i] is node i's
 *  position (NED, m), at_surface[i] whether it is at the surface (radio). */
void com_step(com_net *c, double t, const double (*pos)[3], const int *at_surface);

/** Takes the oldest delivered message for node i into *out; 0 when there is none. */
int com_receive(com_net *c, int i, com_msg *out);

/** Cuts node i off (fault injection) or restores it. */
void com_set_blackout(com_net *c, int i, int on);

/** Takes node i out of the net (on: a vehicle not yet launched or already recovered) or
 *  back in: an absent node keeps its queue silent and is not among a broadcast's
 *  receivers. */
void com_set_absent(com_net *c, int i, int on);

/** The probability that a message over range r is lost to noise (0..1, 1 past range). */
double com_loss_probability(const com_def *d, double range_m);

#endif
