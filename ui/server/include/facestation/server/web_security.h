// Who is talking to the station's server (issue 11, item 4): session tokens (256 random bits, sent
// only as an HttpOnly, SameSite=Strict cookie), a CSRF token per session that every state-changing
// request repeats in a header, and login rate limiting. A session is an operator's (after a login) or
// a kiosk's (bound, once consent is given, to the one subject being enrolled).
#pragma once

#include <chrono>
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
    explicit SessionStore(std::chrono::seconds idle_timeout = std::chrono::minutes(30)) : idle_timeout_(idle_timeout) {}

    // Returns the new session's token (64 hex characters).
    std::string create(WebSession session);
    // The session of a token, refreshed; nullopt for unknown or expired tokens.
    std::optional<WebSession> find(const std::string& token);
    void bind_subject(const std::string& token, std::int64_t subject);
    void remove(const std::string& token);

private:
    std::chrono::seconds idle_timeout_;
    std::mutex mutex_;
    std::map<std::string, WebSession> sessions_;
};

// Failed logins per key (the operator name and, separately, the client address): after
// `max_failures` within `window`, further attempts are refused for `lockout` whatever the password.
class LoginLimiter {
public:
    LoginLimiter(int max_failures = 5, std::chrono::seconds window = std::chrono::minutes(15),
                 std::chrono::seconds lockout = std::chrono::minutes(5))
        : max_failures_(max_failures), window_(window), lockout_(lockout) {}

    // Seconds until `key` may try again (0: now).
    int retry_after_s(const std::string& key);
    void failed(const std::string& key);
    void succeeded(const std::string& key);

private:
    struct Entry {
        int failures = 0;
        std::chrono::steady_clock::time_point first, locked_until;
    };
    int max_failures_;
    std::chrono::seconds window_, lockout_;
    std::mutex mutex_;
    std::map<std::string, Entry> entries_;
};

// 32 random bytes as hex (libsodium's randombytes_buf).
std::string random_token();
// Constant-time comparison (sodium_memcmp) of two tokens.
bool tokens_equal(const std::string& a, const std::string& b);

}  // namespace facestation::server
