/* ehatune_client.h - the C interface of the ehatune client (libehatune_c), for tools written in
 * other languages: MATLAB (loadlibrary/calllib), Python (ctypes), LabVIEW (Call Library Function).
 *
 * Opaque handles, JSON text in and out, int status codes. Every call that produces a document
 * stores a string the caller owns in *out and frees with ehatune_string_free: on success the
 * server's JSON (server/API.md), on failure an error document
 *
 *     {"error": {"kind": "http", "http_status": 400, "code": "out_of_range",
 *                "message": "...", "path": "/tuner/particles", "attempts": 1}}
 *
 * (kind: "transport", "http", "protocol", "timeout", "interrupted", "invalid_argument").
 * *out is set to NULL only when the arguments were unusable (out itself NULL) or memory ran out.
 *
 * A handle may be used by one thread at a time; distinct handles are independent. No call
 * throws or aborts; each returns within its timeout (the handle's, or ehatune_wait's).
 */
#ifndef EHATUNE_CLIENT_H
#define EHATUNE_CLIENT_H

#include <stddef.h>

#if defined(_WIN32)
#define EHATUNE_C_API __declspec(dllexport)
#else
#define EHATUNE_C_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* Status codes. */
#define EHATUNE_OK 0
#define EHATUNE_ERR_INVALID_ARGUMENT 1 /* NULL pointer, bad URL, options or JSON text */
#define EHATUNE_ERR_TRANSPORT 2        /* the server could not be reached */
#define EHATUNE_ERR_HTTP 3             /* the server answered an error (see the document) */
#define EHATUNE_ERR_PROTOCOL 4         /* the server answered something that is not the API */
#define EHATUNE_ERR_TIMEOUT 5          /* the deadline passed */
#define EHATUNE_ERR_INTERRUPTED 6      /* the progress callback asked to stop waiting */
#define EHATUNE_ERR_INTERNAL 7         /* out of memory or a bug: the message says which */

typedef struct ehatune_client ehatune_client;

/* The library's version, e.g. "0.1.0" (static storage). */
EHATUNE_C_API const char* ehatune_version(void);

/* A short name of a status code, e.g. "transport" (static storage). */
EHATUNE_C_API const char* ehatune_status_name(int status);

/* Creates a client of the service at `url` (http://HOST[:PORT]). `options_json` may be NULL or a
 * JSON object with any of: "timeout_seconds" (each call, retries included; 30),
 * "connect_timeout_seconds" (5), "max_attempts" (4), "initial_backoff_seconds" (0.2),
 * "max_backoff_seconds" (5), "jitter" (0.2), "bearer_token" (""). On success *out is the handle
 * (free it with ehatune_client_free); on failure *out is NULL. */
EHATUNE_C_API int ehatune_client_create(const char* url, const char* options_json,
                                        ehatune_client** out);
EHATUNE_C_API void ehatune_client_free(ehatune_client* client);

/* Frees a string the library returned (NULL is fine). */
EHATUNE_C_API void ehatune_string_free(char* text);

/* POST /v1/jobs. `idempotency_key` may be NULL (a random key). *out: the job. */
EHATUNE_C_API int ehatune_submit(ehatune_client* client, const char* spec_json,
                                 const char* idempotency_key, char** out);
/* GET /v1/jobs/{id}. */
EHATUNE_C_API int ehatune_get(ehatune_client* client, const char* id, char** out);
/* GET /v1/jobs?status=&limit=&cursor= (status and cursor may be NULL; limit 0 means 20). */
EHATUNE_C_API int ehatune_list(ehatune_client* client, const char* status, size_t limit,
                               const char* cursor, char** out);
/* GET /v1/jobs/{id}/history?since=N. */
EHATUNE_C_API int ehatune_history(ehatune_client* client, const char* id, size_t since, char** out);
/* GET /v1/jobs/{id}/result (an HTTP 409 error until the job has finished). */
EHATUNE_C_API int ehatune_result(ehatune_client* client, const char* id, char** out);
/* DELETE /v1/jobs/{id}. */
EHATUNE_C_API int ehatune_cancel(ehatune_client* client, const char* id, char** out);
/* POST /v1/simulate. */
EHATUNE_C_API int ehatune_simulate(ehatune_client* client, const char* spec_json, char** out);
/* POST /v1/ziegler-nichols. */
EHATUNE_C_API int ehatune_ziegler_nichols(ehatune_client* client, const char* spec_json,
                                          char** out);

/* Called once per iteration with its JSON (the history entry, plus "total_iterations"); valid
 * only during the call. Return 0 to go on, anything else to stop waiting (the job goes on;
 * ehatune_wait then returns EHATUNE_ERR_INTERRUPTED). */
typedef int (*ehatune_progress_fn)(const char* iteration_json, void* user_data);

/* Follows the job until it finishes (events, falling back to polling), calling `progress` (may
 * be NULL) with each iteration, for at most `timeout_seconds` (<= 0: no limit). *out: the job as
 * it ended - succeeded, failed and cancelled are all EHATUNE_OK; read its "status". */
EHATUNE_C_API int ehatune_wait(ehatune_client* client, const char* id, double timeout_seconds,
                               ehatune_progress_fn progress, void* user_data, char** out);

#ifdef __cplusplus
}
#endif

#endif /* EHATUNE_CLIENT_H */
