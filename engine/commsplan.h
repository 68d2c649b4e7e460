/* SPDX-License-Identifier: MIT
 * commsplan.h — the comms-aware group plan (issue 22, part 3): what the group's links
 * will do along the planned legs, written into the plan's `comms` (plan.h).
 *
 *  - The acoustic TDMA schedule (seed 000 eqs. 2.37–2.38: every message is limited by
 *    the channel's bandwidth I and delayed by ΔT): a slot must carry the largest
 *    message one node sends in it and let it arrive at the farthest member before the
 *    next node talks, slot ≥ 8·bytes / bitrate + range / c + processing + a guard;
 *    the cycle is one slot for each vehicle and one for the RHAB buoy.
 *  - The modem's reach from the water: the passive sonar equation SL − TL − NL ≥ DT
 *    with spherical spreading down to the water depth and cylindrical beyond (Urick,
 *    Principles of Underwater Sound, 3rd ed., §5.8), Francois–Garrison absorption at
 *    the modem's frequency (sonar.h) and the ambient noise by sea state in the
 *    modem's band (sonar.h: Knudsen, Mellen). The worst area counts; the smaller of
 *    that and the modem's setting is the range the plan counts on.
 *  - The leader's reach: the widest any member gets from the leader (its picture, its
 *    plan changes and the buoy over it all need the member within range), and for each
 *    member beyond it at times a relay — the member most often within range of both —
 *    through which its statuses go up and the leader's plan changes come down (the
 *    group run does so, group_link.c). What is beyond the leader and the relay both is
 *    counted (unreached_s) and warned of; a partition that leaves some is re-formed by
 *    plan.c where that fits the limits.
 *  - The leader's windows to the post: the buoy keeps station over the leader and
 *    relays by radio while it is within the radio's range of the post at the launch.
 *    Without the buoy (fleet.buoy false) the windows are the leader's surfacings
 *    (navplan.h), with the time they take: the post then holds what the leader knew of
 *    each vehicle at its last report, aging until the next.
 *  - The expected age of the operator's picture of each vehicle, by phase (transit
 *    out, survey of each area, return): within the buoy's acoustic reach and the
 *    leader within the post's radio reach, one status a cycle, lost with the links'
 *    probability p at the ranges planned, so the mean age is the delay + C/2 +
 *    C·p/(1 − p); through a relay, its hop and half a cycle's wait for its slot more;
 *    out of reach the picture ages by the clock.
 *  - The loss expected per addressed receiver, as the run counts it: each vehicle's
 *    status to every other node in the water, and the buoy's relay of it to the post.
 *  - With contacts to document, the loss and the picture age are averaged over draws of
 *    where the documentations fall (navplan.h's npl_docs): they put the vehicles out of
 *    step with the plan's timing and farther apart. The spread, the relays and the
 *    windows are the plan's own timing's.
 *
 * The modem's source level, frequency, band and detection threshold are Shoal's
 * choices for a small-AUV acoustic modem (CPL_* below), not a data sheet's. No I/O. */
#ifndef SHOAL_ENGINE_COMMSPLAN_H
#define SHOAL_ENGINE_COMMSPLAN_H

#include "comms.h"
#include "plan.h"

#define CPL_STATUS_BYTES 32    /* a vehicle's status (group_int.h's st_msg) */
#define CPL_RELAY_BYTES 40     /* the buoy's relay of one to the post (relay_msg) */
#define CPL_GUARD_S 0.1        /* between slots */
#define CPL_MODEM_KHZ 25.0     /* modem carrier */
#define CPL_MODEM_BAND_HZ 5000.0
#define CPL_MODEM_SL_DB 185.0  /* source level, dB re 1 µPa at 1 m */
#define CPL_MODEM_DT_DB 15.0   /* detection threshold over the noise in band */
#define CPL_STEP_S 10.0
#define CPL_RELAY_BIN_S 60.0  /* stretches of the relay schedule (PLN_RELAY_BINS of them) */

/** The modem's range over water h, m: the sonar equation above, solved by bisection
 *  up to 100 km. */
double cpl_water_range_m(const msn_hydrology *h);

/** The member relaying for member k at time t: the relay of that CPL_RELAY_BIN_S
 *  stretch of the plan, else k's main relay; −1 with none (comms.relay[k] < 0). */
int cpl_relay_at(const pln_comms *c, int k, double t);

/** Fills p->comms for plan p of mission m with acoustic modem ac and radio ra. Warnings
 *  are the caller's to add (comms.beyond_range, comms.slot_min_s > COM_SLOT_S). */
void cpl_plan(const msn_mission *m, pln_plan *p, const com_def *ac, const com_def *ra);

#endif
