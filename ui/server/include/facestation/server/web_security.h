// Who is talking to the station's server: session tokens (256 random bits, sent only as HttpOnly,
// SameSite=Strict cookies), a CSRF token per session that every state-changing request repeats in a
// header, and login rate limiting. A session is an operator's (after a login) or a kiosk's (bound,
// once consent is given, to the one subject being enrolled).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>

namespace facestation::server {

enum class SessionKind { kOperator, kKiosk };

struct WebSession {
    SessionKind kind = SessionKind::kOperator;
    std::string operator_name;    // kOperator
    std::int64_t subject = 0;     // kKiosk: the subject it enrols (0 until consent)
    std::string csrf;             // the token state-changing requests must carry
    std::chrono::steady_clock::time_point last_used;
};

class SessionStore {
public:
    // At most `max_kiosk` kiosk sessions are kept: a new one beyond that drops the least recently used
    // kiosk session that has no subject yet (else the least recently used one), so a script calling
    // the kiosk's start in a loop costs a bounded table and never an operator's session.
    explicit SessionStore(std::chrono::seconds idle_timeout = std::chrono::minutes(30), std::size_t max_kiosk = 32)
        : idle_timeout_(idle_timeout), max_kiosk_(max_kiosk) {}

    // Returns the new session's token (64 hex characters).
    std::string create(WebSession session);
    // The session of a token, refreshed; nullopt for unknown or expired tokens.
    std::optional<WebSession> find(const std::string& token);
    // The same without refreshing it: a long-lived stream re-checks its session on every frame or
    // event, and must not keep an idle session alive by doing so.
    std::optional<WebSession> peek(const std::string& token);
    // How long the session of a token has until it expires unless used (zero: gone).
    std::chrono::milliseconds expires_in(const std::string& token);
    void bind_subject(const std::string& token, std::int64_t subject);
    void remove(const std::string& token);
    std::size_t kiosk_sessions();

private:
    std::chrono::seconds idle_timeout_;
    std::size_t max_kiosk_;
    std::mutex mutex_;
    std::map<std::string, WebSession> sessions_;
};

// Failed logins per key (an operator name, or a client address). After `max_failures` within
// `window`, the key is refused for `lockout`, doubled for every further failure up to `max_lockout`
// (an exponential delay). The count is taken before the password is hashed: admit() reserves an
// attempt, so that N attempts sent at once get at most the free attempts left and the rest a refusal;
// each admitted attempt ends with failed(), succeeded() or released(). At most `max_keys` keys are
// kept (the oldest unlocked ones go first), which bounds the table whatever names are tried.
class LoginLimiter {
public:
    LoginLimiter(int max_failures = 5, std::chrono::seconds window = std::chrono::minutes(15),
                 std::chrono::seconds lockout = std::chrono::minutes(5), std::chrono::seconds max_lockout = std::chrono::hours(1),
                 std::size_t max_keys = 10000)
        : max_failures_(max_failures), window_(window), lockout_(lockout), max_lockout_(std::max(lockout, max_lockout)), max_keys_(max_keys) {}

    // Seconds until `key` may try again (0: now).
    int retry_after_s(const std::string& key);
    // Reserves an attempt: 0 when admitted (end it with failed, succeeded or released), else the
    // seconds to wait (locked, or the attempts left are all in flight).
    int admit(const std::string& key);
    void failed(const std::string& key);
    void succeeded(const std::string& key);
    void released(const std::string& key);  // an admitted attempt that was not tried after all
    std::size_t keys();

private:
    struct Entry {
        int failures = 0, pending = 0;
        std::chrono::steady_clock::time_point first, locked_until, touched;
    };
    Entry& entry(const std::string& key, std::chrono::steady_clock::time_point now);
    int max_failures_;
    std::chrono::seconds window_, lockout_, max_lockout_;
    std::size_t max_keys_;
    std::mutex mutex_;
    std::map<std::string, Entry> entries_;
};

// At most `slots` holders at once, and at most `queue` more waiting (each up to its timeout) for a
// slot; the rest are turned away at once. Bounds the memory of Argon2id checks (64 MiB each).
class ConcurrencyLimit {
public:
    ConcurrencyLimit(int slots, int queue) : slots_(slots), queue_(queue) {}
    // True when a slot was taken (give it back with leave()).
    bool enter(std::chrono::milliseconds timeout);
    void leave();
    int peak() const;  // the most holders there ever were at once

    class Slot {
    public:
        Slot(ConcurrencyLimit& limit, std::chrono::milliseconds timeout) : limit_(limit), held_(limit.enter(timeout)) {}
        ~Slot() {
            if (held_) limit_.leave();
        }
        Slot(const Slot&) = delete;
        Slot& operator=(const Slot&) = delete;
        explicit operator bool() const { return held_; }

    private:
        ConcurrencyLimit& limit_;
        bool held_;
    };

private:
    const int slots_, queue_;
    mutable std::mutex mutex_;
    std::condition_variable cv_;
    int holders_ = 0, waiting_ = 0, peak_ = 0;
};

// 32 random bytes as hex (libsodium's randombytes_buf).
std::string random_token();
// Constant-time comparison (sodium_memcmp) of two tokens.
bool tokens_equal(const std::string& a, const std::string& b);

}  // namespace facestation::server
