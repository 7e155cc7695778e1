// SessionStore, LoginLimiter and the token helpers (web_security.h), on libsodium's randomness.
#include "facestation/server/web_security.h"

#include <sodium.h>

#include "facestation/core/error.h"

namespace facestation::server {

std::string random_token() {
    if (sodium_init() < 0) throw_error(ErrorCode::kInternal, "libsodium could not be initialised");
    unsigned char bytes[32];
    randombytes_buf(bytes, sizeof bytes);
    char hex[2 * sizeof bytes + 1];
    sodium_bin2hex(hex, sizeof hex, bytes, sizeof bytes);
    return hex;
}

bool tokens_equal(const std::string& a, const std::string& b) {
    return a.size() == b.size() && !a.empty() && sodium_memcmp(a.data(), b.data(), a.size()) == 0;
}

std::string SessionStore::create(WebSession session) {
    session.csrf = random_token();
    session.last_used = std::chrono::steady_clock::now();
    const std::string token = random_token();
    std::lock_guard lock(mutex_);
    // Expired sessions are dropped as new ones come, so the table stays bounded by the active ones.
    const auto now = std::chrono::steady_clock::now();
    std::erase_if(sessions_, [&](const auto& kv) { return now - kv.second.last_used > idle_timeout_; });
    sessions_[token] = std::move(session);
    return token;
}

std::optional<WebSession> SessionStore::find(const std::string& token) {
    if (token.empty()) return std::nullopt;
    std::lock_guard lock(mutex_);
    const auto it = sessions_.find(token);
    if (it == sessions_.end()) return std::nullopt;
    const auto now = std::chrono::steady_clock::now();
    if (now - it->second.last_used > idle_timeout_) {
        sessions_.erase(it);
        return std::nullopt;
    }
    it->second.last_used = now;
    return it->second;
}

void SessionStore::bind_subject(const std::string& token, std::int64_t subject) {
    std::lock_guard lock(mutex_);
    const auto it = sessions_.find(token);
    if (it != sessions_.end()) it->second.subject = subject;
}

void SessionStore::remove(const std::string& token) {
    std::lock_guard lock(mutex_);
    sessions_.erase(token);
}

int LoginLimiter::retry_after_s(const std::string& key) {
    std::lock_guard lock(mutex_);
    const auto it = entries_.find(key);
    if (it == entries_.end()) return 0;
    const auto now = std::chrono::steady_clock::now();
    if (it->second.locked_until > now)
        return static_cast<int>(std::chrono::ceil<std::chrono::seconds>(it->second.locked_until - now).count());
    return 0;
}

void LoginLimiter::failed(const std::string& key) {
    std::lock_guard lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    auto& e = entries_[key];
    if (e.failures == 0 || now - e.first > window_) {
        e.failures = 0;
        e.first = now;
    }
    if (++e.failures >= max_failures_) e.locked_until = now + lockout_;
}

void LoginLimiter::succeeded(const std::string& key) {
    std::lock_guard lock(mutex_);
    entries_.erase(key);
}

}  // namespace facestation::server
