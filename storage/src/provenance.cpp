// The stored form of a matrix's provenance (provenance.h): one JSON object, typed fields pulled out.
#include "facestation/storage/provenance.h"

#include <nlohmann/json.hpp>

#include "facestation/core/error.h"

namespace facestation::storage {

using nlohmann::json;

std::string encode_provenance(const MatrixProvenance& p) {
    if (!p.note.empty()) return p.note;
    json j = json::object();
    if (!p.record_json.empty()) {
        j = json::parse(p.record_json, nullptr, /*allow_exceptions=*/false);
        if (!j.is_object()) throw_error(ErrorCode::kInvalidArgument, "a matrix's provenance record must be a JSON object");
    }
    if (!p.method.empty()) j["method"] = p.method;
    if (p.neutral_capture) j["neutral_capture"] = p.neutral_capture->value;
    if (p.artificial) j["artificial"] = true;
    if (p.expression_to_neutral) {
        json t = json::array();
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) t.push_back((*p.expression_to_neutral)(r, c));
        j["alignment"]["expression_to_neutral"] = std::move(t);
    }
    return j.empty() ? std::string() : j.dump();
}

MatrixProvenance decode_provenance(const std::string& text) {
    MatrixProvenance p;
    json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (!j.is_object()) {
        p.note = text;
        return p;
    }
    if (const auto it = j.find("neutral_capture"); it != j.end() && it->is_number_integer()) {
        p.neutral_capture = CaptureId(it->get<std::int64_t>());
        j.erase(it);
    }
    if (const auto it = j.find("artificial"); it != j.end() && it->is_boolean()) {
        p.artificial = it->get<bool>();
        j.erase(it);
    }
    if (const auto it = j.find("method"); it != j.end() && it->is_string()) {
        p.method = it->get<std::string>();
        j.erase(it);
    }
    if (const auto a = j.find("alignment"); a != j.end() && a->is_object()) {
        if (const auto t = a->find("expression_to_neutral"); t != a->end() && t->is_array() && t->size() == 16) {
            Eigen::Matrix4d T;
            bool numbers = true;
            for (int r = 0; r < 4; ++r)
                for (int c = 0; c < 4; ++c) {
                    const auto& v = (*t)[static_cast<std::size_t>(r * 4 + c)];
                    numbers = numbers && v.is_number();
                    T(r, c) = numbers ? v.get<double>() : 0.0;
                }
            if (numbers) {
                p.expression_to_neutral = T;
                a->erase(t);
                if (a->empty()) j.erase(a);
            }
        }
    }
    if (!j.empty()) p.record_json = j.dump();
    return p;
}

}  // namespace facestation::storage
