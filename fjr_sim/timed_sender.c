/* A thread that publishes serialized messages at given CLOCK_MONOTONIC times (fjr_sim.timed_sender).

The emulated arm's driver side: its next state is computed ahead, in Python, and handed here with
its due time; this thread (C, off the interpreter's lock, SCHED_FIFO where allowed) waits until
that time, publishes the bytes on an rcl publisher of the caller's node and records when they
went out. A message offered after its due time goes out at once. Messages go out in the order
offered; the caller reads back each one's send time and rcl return code with
fjr_sender_wait_sent, in the same order. A queue of SLOTS messages: fjr_sender_offer refuses
one more until the oldest sent one was read back. One thread offers and reads back; any may stop.
*/
#define _GNU_SOURCE
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rcl/publisher.h"

#define SLOTS 64

typedef struct {
  int64_t due_ns, sent_ns;
  int rc;
  rcl_serialized_message_t message;
} slot_t;

typedef struct {
  const rcl_publisher_t *publisher;
  pthread_t thread;
  pthread_mutex_t lock;
  pthread_cond_t changed;
  int stopping, realtime;
  uint64_t offered, sent, read;  /* counts: offered >= sent >= read, offered - read <= SLOTS */
  slot_t slots[SLOTS];
} fjr_sender;

static int64_t now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

static struct timespec timespec_of(int64_t ns) {
  struct timespec t = {ns / 1000000000LL, ns % 1000000000LL};
  return t;
}

/* The thread: each message at its due time, waiting on the condition variable (a monotonic
   hrtimer, as clock_nanosleep's) so that fjr_sender_stop wakes it at once. The lock is held
   but while it waits; the check of `stopping` and the publishing are under it. */
static void *run(void *arg) {
  fjr_sender *s = arg;
  pthread_mutex_lock(&s->lock);
  while (!s->stopping) {
    if (s->sent == s->offered) {
      pthread_cond_wait(&s->changed, &s->lock);
      continue;
    }
    slot_t *slot = &s->slots[s->sent % SLOTS];
    if (now_ns() < slot->due_ns) {
      struct timespec due = timespec_of(slot->due_ns);
      pthread_cond_timedwait(&s->changed, &s->lock, &due);
      continue;  /* (due, stopped or another offer: look again) */
    }
    slot->rc = rcl_publish_serialized_message(s->publisher, &slot->message, NULL);
    slot->sent_ns = now_ns();
    s->sent++;
    pthread_cond_broadcast(&s->changed);
  }
  pthread_mutex_unlock(&s->lock);
  return NULL;
}

/* A sender on `publisher` (an rcl_publisher_t* that outlives it), its thread at SCHED_FIFO
   `priority` if > 0 and allowed (fjr_sender_realtime says whether); NULL if out of memory or
   no thread could be started. */
fjr_sender *fjr_sender_new(const void *publisher, int priority) {
  fjr_sender *s = calloc(1, sizeof *s);
  if (!s) return NULL;
  s->publisher = publisher;
  pthread_mutex_init(&s->lock, NULL);
  pthread_condattr_t monotonic;  /* its waits are until CLOCK_MONOTONIC times */
  pthread_condattr_init(&monotonic);
  pthread_condattr_setclock(&monotonic, CLOCK_MONOTONIC);
  pthread_cond_init(&s->changed, &monotonic);
  pthread_condattr_destroy(&monotonic);
  rcutils_allocator_t allocator = rcutils_get_default_allocator();
  for (int i = 0; i < SLOTS; i++) s->slots[i].message.allocator = allocator;
  if (pthread_create(&s->thread, NULL, run, s) != 0) {
    free(s);
    return NULL;
  }
  if (priority > 0) {
    struct sched_param param = {.sched_priority = priority};
    s->realtime = pthread_setschedparam(s->thread, SCHED_FIFO, &param) == 0;
  }
  pthread_setname_np(s->thread, "fjr-sender");
  return s;
}

int fjr_sender_realtime(const fjr_sender *s) { return s->realtime; }

/* Queue `length` bytes (a CDR-serialized message) to go out at `due_ns`: 0, or -1 if the queue
   is full (read back the sent ones first), -2 if out of memory. */
int fjr_sender_offer(fjr_sender *s, int64_t due_ns, const uint8_t *data, size_t length) {
  pthread_mutex_lock(&s->lock);
  int full = s->offered - s->read >= SLOTS;
  pthread_mutex_unlock(&s->lock);
  if (full) return -1;
  slot_t *slot = &s->slots[s->offered % SLOTS];  /* only this caller writes a free slot */
  rcl_serialized_message_t *m = &slot->message;
  if (m->buffer_capacity < length) {
    uint8_t *grown = realloc(m->buffer, length);
    if (!grown) return -2;
    m->buffer = grown;
    m->buffer_capacity = length;
  }
  memcpy(m->buffer, data, length);
  m->buffer_length = length;
  slot->due_ns = due_ns;
  pthread_mutex_lock(&s->lock);
  s->offered++;
  pthread_cond_broadcast(&s->changed);
  pthread_mutex_unlock(&s->lock);
  return 0;
}

/* Wait up to `timeout_ns` for the oldest message not read back to go out: 1 and its due time,
   send time and rcl return code; 0 if it did not go out in time, or the sender is stopped. */
int fjr_sender_wait_sent(fjr_sender *s, int64_t timeout_ns, int64_t *due_ns, int64_t *sent_ns,
                         int *rc) {
  struct timespec t = timespec_of(now_ns() + timeout_ns);
  pthread_mutex_lock(&s->lock);
  int err = 0;
  while (s->read == s->sent && !s->stopping && err != ETIMEDOUT) {
    err = pthread_cond_timedwait(&s->changed, &s->lock, &t);
  }
  int got = s->read < s->sent && !s->stopping;
  if (got) {
    slot_t *slot = &s->slots[s->read % SLOTS];
    *due_ns = slot->due_ns;
    *sent_ns = slot->sent_ns;
    *rc = slot->rc;
    s->read++;
  }
  pthread_mutex_unlock(&s->lock);
  return got;
}

/* Send nothing more: once this returns, no message goes out (waiting ones are dropped), and
   fjr_sender_wait_sent returns at once. It does not wait for the thread to end. */
void fjr_sender_stop(fjr_sender *s) {
  pthread_mutex_lock(&s->lock);
  s->stopping = 1;
  pthread_cond_broadcast(&s->changed);
  pthread_mutex_unlock(&s->lock);
}

/* Stop, wait for the thread to end (it does at once) and free the sender. */
void fjr_sender_free(fjr_sender *s) {
  fjr_sender_stop(s);
  pthread_join(s->thread, NULL);
  for (int i = 0; i < SLOTS; i++) free(s->slots[i].message.buffer);
  pthread_mutex_destroy(&s->lock);
  pthread_cond_destroy(&s->changed);
  free(s);
}
