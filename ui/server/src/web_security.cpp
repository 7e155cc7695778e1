// SessionStore, LoginLimiter, ConcurrencyLimit and the token helpers (web_security.h), on libsodium's
// randomness.
#include "facestation/server/web_security.h"

#include <sodium.h>

#include <algorithm>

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

// ---------------------------------------------------------------- sessions

std::string SessionStore::create(WebSession session) {
    session.csrf = random_token();
    session.last_used = std::chrono::steady_clock::now();
    const std::string token = random_token();
    std::lock_guard lock(mutex_);
    // Expired sessions are dropped as new ones come, so the table stays bounded by the active ones.
    const auto now = std::chrono::steady_clock::now();
    std::erase_if(sessions_, [&](const auto& kv) { return now - kv.second.last_used > idle_timeout_; });
    if (session.kind == SessionKind::kKiosk) {
        for (;;) {
            std::size_t kiosks = 0;
            auto victim = sessions_.end();
            for (auto it = sessions_.begin(); it != sessions_.end(); ++it) {
                if (it->second.kind != SessionKind::kKiosk) continue;
                ++kiosks;
                const bool better = victim == sessions_.end() ||
                                    (it->second.subject == 0) > (victim->second.subject == 0) ||
                                    ((it->second.subject == 0) == (victim->second.subject == 0) && it->second.last_used < victim->second.last_used);
                if (better) victim = it;
            }
            if (kiosks < max_kiosk_ || victim == sessions_.end()) break;
            sessions_.erase(victim);
        }
    }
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

std::optional<WebSession> SessionStore::peek(const std::string& token) {
    if (token.empty()) return std::nullopt;
    std::lock_guard lock(mutex_);
    const auto it = sessions_.find(token);
    if (it == sessions_.end() || std::chrono::steady_clock::now() - it->second.last_used > idle_timeout_) return std::nullopt;
    return it->second;
}

std::chrono::milliseconds SessionStore::expires_in(const std::string& token) {
    std::lock_guard lock(mutex_);
    const auto it = sessions_.find(token);
    if (it == sessions_.end()) return std::chrono::milliseconds(0);
    const auto left = idle_timeout_ - (std::chrono::steady_clock::now() - it->second.last_used);
    return std::max(std::chrono::milliseconds(0), std::chrono::duration_cast<std::chrono::milliseconds>(left));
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

std::size_t SessionStore::kiosk_sessions() {
    std::lock_guard lock(mutex_);
    return static_cast<std::size_t>(std::count_if(sessions_.begin(), sessions_.end(), [](const auto& kv) { return kv.second.kind == SessionKind::kKiosk; }));
}

// ---------------------------------------------------------------- login limits

namespace {
int seconds_until(std::chrono::steady_clock::time_point t, std::chrono::steady_clock::time_point now) {
    return t > now ? static_cast<int>(std::chrono::ceil<std::chrono::seconds>(t - now).count()) : 0;
}
}  // namespace

LoginLimiter::Entry& LoginLimiter::entry(const std::string& key, std::chrono::steady_clock::time_point now) {
    auto it = entries_.find(key);
    if (it == entries_.end()) {
        if (entries_.size() >= max_keys_) {
            // Full: forget what no longer matters (windows over, locks ended, nothing in flight), then, if
            // still full, the oldest unlocked key, then the lock that ends first.
            std::erase_if(entries_, [&](const auto& kv) {
                const auto& e = kv.second;
                return e.pending == 0 && e.locked_until <= now && now - e.first > window_;
            });
            if (entries_.size() >= max_keys_) {
                auto victim = entries_.end();
                for (auto i = entries_.begin(); i != entries_.end(); ++i) {
                    if (i->second.pending > 0) continue;
                    const bool locked = i->second.locked_until > now;
                    if (victim == entries_.end()) {
                        victim = i;
                        continue;
                    }
                    const bool vlocked = victim->second.locked_until > now;
                    if (locked != vlocked ? !locked
                                          : (locked ? i->second.locked_until < victim->second.locked_until : i->second.touched < victim->second.touched))
                        victim = i;
                }
                if (victim != entries_.end()) entries_.erase(victim);
            }
        }
        it = entries_.emplace(key, Entry{}).first;
    }
    auto& e = it->second;
    if (e.failures > 0 && e.locked_until <= now && now - e.first > window_) e.failures = 0;  // the window is over
    e.touched = now;
    return e;
}

int LoginLimiter::retry_after_s(const std::string& key) {
    std::lock_guard lock(mutex_);
    const auto it = entries_.find(key);
    if (it == entries_.end()) return 0;
    return seconds_until(it->second.locked_until, std::chrono::steady_clock::now());
}

int LoginLimiter::admit(const std::string& key) {
    std::lock_guard lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    auto& e = entry(key, now);
    if (const int wait = seconds_until(e.locked_until, now)) return wait;
    // The free attempts left are all being checked now: wait for their outcome.
    if (e.failures + e.pending >= max_failures_) return 1;
    if (e.failures == 0 && e.pending == 0) e.first = now;
    ++e.pending;
    return 0;
}

void LoginLimiter::failed(const std::string& key) {
    std::lock_guard lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    auto& e = entry(key, now);
    if (e.pending > 0) --e.pending;
    if (e.failures == 0) e.first = now;
    if (++e.failures >= max_failures_) {
        // lockout, 2 x lockout, 4 x ... for every failure past the limit, up to max_lockout.
        const int doublings = std::min(e.failures - max_failures_, 20);
        const auto lock_for = std::min<std::chrono::seconds>(max_lockout_, lockout_ * (std::int64_t{1} << doublings));
        e.locked_until = now + lock_for;
    }
}

void LoginLimiter::succeeded(const std::string& key) {
    std::lock_guard lock(mutex_);
    const auto it = entries_.find(key);
    if (it == entries_.end()) return;
    if (it->second.pending > 1) {
        --it->second.pending;
        it->second.failures = 0;
        it->second.locked_until = {};
    } else {
        entries_.erase(it);
    }
}

void LoginLimiter::released(const std::string& key) {
    std::lock_guard lock(mutex_);
    const auto it = entries_.find(key);
    if (it != entries_.end() && it->second.pending > 0) --it->second.pending;
}

std::size_t LoginLimiter::keys() {
    std::lock_guard lock(mutex_);
    return entries_.size();
}

// ---------------------------------------------------------------- concurrency

bool ConcurrencyLimit::enter(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    if (holders_ >= slots_) {
        if (waiting_ >= queue_) return false;
        ++waiting_;
        const bool got = cv_.wait_for(lock, timeout, [&] { return holders_ < slots_; });
        --waiting_;
        if (!got) return false;
    }
    ++holders_;
    peak_ = std::max(peak_, holders_);
    return true;
}

void ConcurrencyLimit::leave() {
    std::lock_guard lock(mutex_);
    --holders_;
    cv_.notify_one();
}

int ConcurrencyLimit::peak() const {
    std::lock_guard lock(mutex_);
    return peak_;
}

}  // namespace facestation::server
