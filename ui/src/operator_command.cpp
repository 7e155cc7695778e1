// `facestation operator add|remove|passwd|list`: the console's operator accounts (Argon2id hashes in
// <data>/operators.json). The password is read from the terminal without echo, or from one line of
// standard input when that is not a terminal; never from the command line (it would be in the
// process list and the shell history).
#include <termios.h>
#include <unistd.h>

#include <iostream>

#include "facestation/core/error.h"
#include "facestation/server/operator_accounts.h"
#include "facestation/storage/data_dir.h"
#include "facestation/ui/cli_support.h"

namespace facestation::ui {
namespace {

struct OperatorArgs {
    std::string data, name;
};

std::string read_password(const std::string& prompt) {
    std::string line;
    if (isatty(STDIN_FILENO)) {
        termios old{};
        tcgetattr(STDIN_FILENO, &old);
        termios quiet = old;
        quiet.c_lflag &= ~static_cast<tcflag_t>(ECHO);
        std::cerr << prompt << std::flush;
        tcsetattr(STDIN_FILENO, TCSANOW, &quiet);
        std::getline(std::cin, line);
        tcsetattr(STDIN_FILENO, TCSANOW, &old);
        std::cerr << "\n";
    } else if (!std::getline(std::cin, line)) {
        throw_error(ErrorCode::kInvalidArgument, "no password on standard input");
    }
    return line;
}

std::string new_password() {
    const std::string p = read_password("new password: ");
    if (isatty(STDIN_FILENO) && read_password("again: ") != p) throw_error(ErrorCode::kInvalidArgument, "the passwords differ");
    return p;
}

server::OperatorAccounts accounts(const OperatorArgs& a) {
    const auto dir = a.data.empty() ? storage::default_data_dir() : std::filesystem::path(a.data);
    return server::OperatorAccounts(server::OperatorAccounts::file_in(dir));
}

void add_operator_command(CLI::App& app, int& exit_status) {
    auto a = std::make_shared<OperatorArgs>();
    auto* cmd = app.add_subcommand("operator", "Operator accounts of the console: add, remove, passwd, list");
    cmd->require_subcommand(1);
    auto* add = cmd->add_subcommand("add", "Add an operator (password from the terminal or one line of stdin)");
    add->add_option("name", a->name, "operator name")->required();
    add_data_option(*add, a->data);
    add->callback([a, &exit_status] {
        exit_status = run_reporting_errors(false, [&] {
            accounts(*a).add(a->name, new_password());
            std::cout << "operator " << a->name << " added" << std::endl;
        });
    });
    auto* rm = cmd->add_subcommand("remove", "Remove an operator");
    rm->add_option("name", a->name, "operator name")->required();
    add_data_option(*rm, a->data);
    rm->callback([a, &exit_status] {
        exit_status = run_reporting_errors(false, [&] {
            accounts(*a).remove(a->name);
            std::cout << "operator " << a->name << " removed" << std::endl;
        });
    });
    auto* pw = cmd->add_subcommand("passwd", "Set an operator's password");
    pw->add_option("name", a->name, "operator name")->required();
    add_data_option(*pw, a->data);
    pw->callback([a, &exit_status] {
        exit_status = run_reporting_errors(false, [&] {
            accounts(*a).set_password(a->name, new_password());
            std::cout << "password of " << a->name << " changed" << std::endl;
        });
    });
    auto* ls = cmd->add_subcommand("list", "List the operators (names only)");
    add_data_option(*ls, a->data);
    ls->callback([a, &exit_status] {
        exit_status = run_reporting_errors(false, [&] {
            for (const auto& o : accounts(*a).list()) std::cout << o.name << std::endl;
        });
    });
}
const bool kRegistered = register_command(add_operator_command);

}  // namespace
}  // namespace facestation::ui
