// The operator's session: login (rate limited, Argon2id checks bounded), logout, and who the caller is.
#include <cctype>
#include <chrono>


// Last (server_state.h): it includes httplib.
#include "server_state.h"

namespace facestation::server {

void StationServer::Impl::session_routes() {
    // The attempt is counted before its password is hashed (LoginLimiter::admit), and at most
    // login_hash_slots Argon2id checks run at once with login_hash_queue more waiting: N wrong
    // passwords sent at once get at most the free attempts left as 401 and the rest 429, and the
    // memory of the checks is bounded (64 MiB each) whatever the rate.
    post("/api/login", [this](const httplib::Request& req, httplib::Response& res) {
        const json body = body_json(req);
        const std::string name = body.at("name").get<std::string>();
        const std::string password = body.at("password").get<std::string>();
        // A name no account can have shares one key, so that the table stays small and 429s reveal
        // nothing about which names exist.
        bool valid_name = !name.empty() && name.size() <= 64;
        for (const char ch : name) valid_name = valid_name && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-');
        const std::string by_name = valid_name ? "name:" + name : "name:<invalid>", by_address = "addr:" + req.remote_addr;
        const auto refuse = [&](int wait, const std::string& message) {
            res.set_header("Retry-After", std::to_string(wait));
            fail(429, "rate_limited", message);
        };
        if (const int wait = address_limit.admit(by_address))
            refuse(wait, "too many failed logins from this address: try again in " + std::to_string(wait) + " s");
        if (const int wait = account_limit.admit(by_name)) {
            address_limit.released(by_address);
            refuse(wait, "too many failed logins for this name: try again in " + std::to_string(wait) + " s");
        }
        bool ok = false;
        try {
            ConcurrencyLimit::Slot slot(hashing, std::chrono::seconds(2));
            if (!slot) refuse(1, "the station is checking other logins: try again in a moment");
            ok = password.size() <= 1024 && accounts.verify(name, password);
        } catch (...) {
            account_limit.released(by_name);
            address_limit.released(by_address);
            throw;
        }
        Caller who{{SessionKind::kOperator, name, 0, "", {}}, ""};
        if (!ok) {
            account_limit.failed(by_name);
            address_limit.failed(by_address);
            {
                storage::CatalogueOptions co;
                co.actor = "server";
                storage::Catalogue(options.data_dir, co).audit().record_action("operator.login_failed", "operator", 0, json{{"name_length", name.size()}}.dump());
            }
            fail(401, "unauthenticated", "wrong name or password");
        }
        account_limit.succeeded(by_name);
        address_limit.released(by_address);  // a success spends no budget, and restores none
        const std::string token = sessions.create({SessionKind::kOperator, name, 0, "", {}});
        const auto s = sessions.find(token);
        audit(who, "operator.login", "operator", 0);
        res.set_header("Set-Cookie", cookie(kCookie, token));
        send_json(res, {{"operator", name}, {"csrf", s->csrf}});
    });
    // Ends the caller's session (the operator's when the browser holds both); every stream of that
    // session ends at its next frame or event.
    post("/api/logout", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_session(req);
        require_csrf(req, c);
        if (c.is_operator()) audit(c, "operator.logout", "operator", 0);
        sessions.remove(c.token);
        hub.wake_readers();
        res.set_header("Set-Cookie", cookie(c.is_operator() ? kCookie : kKioskCookie, "", true));
        send_json(res, {{"ok", true}});
    });
    get("/api/me", [this](const httplib::Request& req, httplib::Response& res) {
        const Caller c = require_session(req);
        send_json(res, {{"kind", c.is_operator() ? "operator" : "kiosk"},
                        {"operator", c.session.operator_name},
                        {"subject", c.session.subject},
                        {"csrf", c.session.csrf}});
    });
}

}  // namespace facestation::server
