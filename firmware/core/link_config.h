/* Link protocol v2 tunables (protocol/LINK.md "Messages and fragments", "Timing budget"). The fragment size is
 * each sender's choice (receivers accept any frame up to LINK_MAX_PAYLOAD); these are the defaults,
 * chosen by measurement at 1% byte corruption + 1% byte drops (LINK.md gives the numbers). */
#ifndef LINK_CONFIG_H
#define LINK_CONFIG_H

/* Payload bytes per DATA frame the controller sends (compile-time: the firmware has no option parser).
 * Range LINK_FRAGMENT_MIN .. LINK_MAX_PAYLOAD. */
#ifndef LINK_FRAGMENT_CONTROLLER
#define LINK_FRAGMENT_CONTROLLER 16u
#endif

/* The host's default (braced --link-fragment, brace-link --fragment, Session(fragment=...)). */
#ifndef LINK_FRAGMENT_HOST
#define LINK_FRAGMENT_HOST 16u
#endif

#endif
