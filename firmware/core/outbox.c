/* The outbox (see outbox.h): a ring of OUTBOX_CAPACITY messages in front of the link window. */
#include "outbox.h"

#include "hal.h"

void outbox_put(outbox *ob, link_type type, const link_message *msg) {
    if (ob->count >= OUTBOX_CAPACITY) {
        ob->overflows++;
        return;
    }
    outbox_item *it = &ob->item[(ob->head + ob->count) % OUTBOX_CAPACITY];
    it->type = type;
    it->msg = *msg;
    ob->count++;
}

void outbox_flush(outbox *ob, link_session *link) {
    while (ob->count > 0 && link_session_can_send(link, ob->item[ob->head].type)) {
        outbox_item *it = &ob->item[ob->head];
        if (link_session_send(link, it->type, &it->msg, hal_micros(), NULL) != BRACE_OK) {
            break;
        }
        ob->head = (uint8_t)((ob->head + 1u) % OUTBOX_CAPACITY);
        ob->count--;
    }
}

void outbox_clear(outbox *ob) {
    ob->count = 0;
}
