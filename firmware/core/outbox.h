/* Reliable messages waiting for room in the link window: the controller's answers (link_ack_t,
 * a requested status) and fault reports, sent oldest first as the window opens. A full outbox
 * drops the new message and counts it. */
#ifndef OUTBOX_H
#define OUTBOX_H
#include <stdint.h>
#include "link_session.h"

#define OUTBOX_CAPACITY 8u

typedef struct {
    link_type type;
    link_message msg;
} outbox_item;

typedef struct {
    outbox_item item[OUTBOX_CAPACITY];
    uint8_t head, count;
    uint32_t overflows; /* messages dropped because the outbox was full */
} outbox;

/* Queue a copy of msg (or count an overflow). */
void outbox_put(outbox *ob, link_type type, const link_message *msg);
/* Send what the link window takes now, oldest first. */
void outbox_flush(outbox *ob, link_session *link);
/* Forget what waits (a new host session: the old one's answers are void). */
void outbox_clear(outbox *ob);

#endif
