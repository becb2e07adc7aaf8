// The `ehatune` command line on CLI11: one table of subcommands (their positional arguments,
// options, help and example), from which CLI11 builds the parser and the help, and from which the
// bash and zsh completion scripts are generated (`ehatune completion bash|zsh`). The commands
// themselves (commands.hpp) get the parsed values as an Arguments.

#include "ehatune/cli/command_line.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <ostream>
#include <sstream>

#include "commands.hpp"
#include "completion.hpp"
#include "ehatune/server/config.hpp"
#include "ehatune/wire/spec_error.hpp"
#include "version.hpp"

namespace ehatune::cli {

namespace {

using Handler = std::function<int(const Arguments&, std::ostream&, std::ostream&)>;

/// The options of the commands that talk to the service.
std::vector<OptionSpec> service_options(std::vector<std::string> outputs) {
  std::string formats;
  for (const std::string& o : outputs) formats += (formats.empty() ? "" : "|") + o;
  return {
      {"url", "URL", "the service (else EHATUNE_URL, else http://127.0.0.1:8080)", {}, "Service"},
      {"token", "T", "bearer token (else EHATUNE_TOKEN)", {}, "Service"},
      {"timeout", "S", "seconds each request may take, retries included (30)", {}, "Service"},
      {"cacert", "FILE", "CA certificates (PEM) for https (else EHATUNE_CACERT)", {}, "Service"},
      {"output", formats,
       std::find(outputs.begin(), outputs.end(), "csv") != outputs.end()
           ? "output (table on a terminal, else json; csv: trace or history)"
           : "output (table on a terminal, else json)",
       outputs, "Service"},
  };
}

std::vector<OptionSpec> with(std::vector<OptionSpec> a, const std::vector<OptionSpec>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

/// What `serve --help` says of each setting; a setting the server adds later than this table
/// still gets its flag (from server::setting_names()), with a generic line.
OptionSpec serve_setting(const std::string& name) {
  struct Help {
    std::string value;
    std::string text;
  };
  static const std::map<std::string, Help> help{
      {"host", {"ADDR", "address to listen on (127.0.0.1)"}},
      {"port", {"PORT", "port to listen on (8080; 0: any free port)"}},
      {"threads", {"N", "oneTBB threads for the jobs (0: all cores)"}},
      {"max-running-jobs", {"K", "tuning jobs running at once (2)"}},
      {"queue-limit", {"Q", "jobs waiting beyond the running ones, then 429 (64)"}},
      {"data-dir", {"DIR", "directory of the default database"}},
      {"db", {"PATH", "job database file or :memory: (DIR/ehatune.db)"}},
      {"checkpoint-every", {"N", "checkpoint a swarm every N iterations (1)"}},
      {"checkpoint-seconds", {"S", "... or every S seconds (0: off)"}},
      {"retention", {"AGE", "delete finished jobs after AGE, e.g. 30d (0: keep)"}},
      {"auth-tokens", {"FILE", "bearer tokens, one a line (none: no auth)"}},
      {"max-connections", {"N", "connections open at once (1024)"}},
      {"max-event-streams", {"N", "event-stream followers at once (256)"}},
      {"header-timeout", {"S", "seconds for a request's headers (5)"}},
      {"keep-alive-timeout", {"S", "idle keep-alive connections close after S (5)"}},
      {"io-timeout", {"S", "a stalled body read or write closes after S (10)"}},
      {"http-workers", {"N", "threads answering requests (0: twice the cores, 4 to 64)"}},
      {"tls-cert", {"FILE", "PEM certificate chain: serve HTTPS only"}},
      {"tls-key", {"FILE", "PEM private key of --tls-cert"}},
      {"worker-nice", {"N", "nice value of the tuning threads (19), or idle (SCHED_IDLE)"}},
  };
  const auto it = help.find(name);
  // A setting the server adds later than this table still gets its flag, with a generic line.
  const Help h = it != help.end() ? it->second : Help{"VALUE", "see README \"Configuration\""};
  return {name, h.value, h.text + " [" + server::environment_variable(name) + "]", {}, ""};
}

struct Command {
  CommandSpec spec;
  Handler handler;
};

std::vector<Command> commands() {
  std::vector<OptionSpec> serve_options;
  for (const std::string& name : server::setting_names()) {
    serve_options.push_back(serve_setting(name));
  }
  serve_options.push_back(
      {"config", "FILE", "config file of `name = value` lines [EHATUNE_CONFIG]", {}, ""});
  serve_options.push_back({"print-config", "", "print the effective settings and exit", {}, ""});
  const PositionalSpec spec_file{"SPEC.json", "the job spec (- for standard input)", true};
  const PositionalSpec job_id{"ID", "a job id (job-3)", true};
  return {
      {{"paper",
        "Engine",
        "the paper's experiment: ZN, PSO, Tables I and II",
        "The paper's experiment on the reference rig: Ziegler-Nichols, the PSO job warm-started "
        "from its gains, Tables I and II. Through the service with --url or EHATUNE_URL, else "
        "here.",
        {},
        with({{"json", "", "print JSON instead of the tables", {}, ""},
              {"threads", "N", "threads here (0: all cores; the service has its own)", {}, ""},
              {"seed", "S", "PSO seed (1)", {}, ""},
              {"no-warm-start", "", "start the swarm without the ZN gains", {}, ""},
              {"quiet", "", "no progress on stderr", {}, ""},
              {"local", "", "run here even when EHATUNE_URL is set", {}, ""}},
             service_options({"json", "table"})),
        "ehatune paper --seed 1 --threads 2"},
       paper_command},
      {{"simulate",
        "Engine",
        "one closed-loop run of the spec's controller",
        "One closed-loop run of the spec's controller: status, cost, metrics, trace (JSON unless "
        "--output says otherwise). On the service with --url or EHATUNE_URL, else here. Exit 1 "
        "when the simulation failed (diverged, stroke_limit).",
        {spec_file},
        with({{"local", "", "run here even when EHATUNE_URL is set", {}, ""}},
             service_options({"json", "table", "csv"})),
        "ehatune simulate spec.json --output csv > trace.csv"},
       simulate_command},
      {{"tune",
        "Engine",
        "the spec's tuning job, here",
        "The spec's tuning job, here: the result (gains, cost, metrics, trace, history, the "
        "spec) as JSON on stdout, progress on stderr (a bar on a terminal).",
        {spec_file},
        {{"threads", "N", "threads (0: all cores)", {}, ""},
         {"quiet", "", "no progress on stderr", {}, ""},
         {"data", "FILE.csv", "measured samples t,u,x_p or t,x_r,x_p: the spec's data", {}, ""}},
        "ehatune tune spec.json --threads 2 > result.json"},
       tune_command},
      {{"spec",
        "Engine",
        "the normalised spec, every default filled in",
        "The normalised spec, every default filled in; without SPEC.json, the paper job.",
        {{"SPEC.json", "the job spec (- for standard input)", false}},
        {},
        "ehatune spec > paper.json"},
       spec_command},
      {{"serve",
        "Service",
        "the HTTP/JSON tuning service",
        "The HTTP/JSON tuning service, until SIGTERM or SIGINT. Jobs live in an SQLite database "
        "and survive restarts. Settings: flags > EHATUNE_* variables > config file > defaults "
        "(--print-config shows them); access log on stderr.",
        {},
        serve_options,
        "ehatune serve --port 8080 --threads 2 --db /var/lib/ehatune/ehatune.db"},
       serve_command},
      {{"submit",
        "Against the service",
        "submit a tuning job (--wait: follow it)",
        "Submit a tuning job; with --wait follow it to its end, progress on stderr. Ctrl-C while "
        "following asks whether to cancel the job (exit 1) or detach (exit 130).",
        {spec_file},
        with({{"wait", "", "follow the job to its end", {}, ""},
              {"quiet", "", "no progress on stderr", {}, ""},
              {"wait-timeout", "S", "stop following after S seconds (exit 1)", {}, ""},
              {"idempotency-key", "K", "a retry with the same key returns the same job", {}, ""},
              {"data", "FILE.csv", "measured samples t,u,x_p or t,x_r,x_p: the spec's data", {},
               ""},
              {"plant-from", "ID", "the fitted plant of identification job ID as the plant", {},
               ""}},
             service_options({"json", "table"})),
        "ehatune submit spec.json --wait --url http://lab-server:8080"},
       submit_command},
      {{"wait",
        "Against the service",
        "follow a job to its end",
        "Follow a job to its end, progress on stderr. Ctrl-C asks whether to cancel the job (exit "
        "1) or detach (exit 130).",
        {job_id},
        with({{"quiet", "", "no progress on stderr", {}, ""},
              {"wait-timeout", "S", "stop following after S seconds (exit 1)", {}, ""}},
             service_options({"json", "table"})),
        "ehatune wait job-3"},
       wait_command},
      {{"status",
        "Against the service",
        "a job: status, progress, best so far",
        "",
        {job_id},
        service_options({"json", "table"}),
        "ehatune status job-3 --output json"},
       status_command},
      {{"history",
        "Against the service",
        "a job's gbest history, one entry per iteration",
        "",
        {job_id},
        with({{"since", "N", "only the iterations after N", {}, ""}},
             service_options({"json", "table", "csv"})),
        "ehatune history job-3 --output csv > history.csv"},
       history_command},
      {{"result",
        "Against the service",
        "a job's result: gains, cost, metrics, trace",
        "A finished job's result: gains, cost, metrics, trace (--output csv: the trace). Exit 1 "
        "while it has none (409).",
        {job_id},
        service_options({"json", "table", "csv"}),
        "ehatune result job-3 --output csv > trace.csv"},
       result_command},
      {{"cancel",
        "Against the service",
        "cancel a job",
        "Cancel a job; a running job stops within one iteration.",
        {job_id},
        service_options({"json", "table"}),
        "ehatune cancel job-3"},
       cancel_command},
      {{"list",
        "Against the service",
        "jobs, newest first",
        "",
        {},
        with({{"status",
               "S",
               "only jobs in this state",
               {"queued", "running", "succeeded", "failed", "cancelled"},
               ""},
              {"limit", "N", "jobs per page, 1-100 (20)", {}, ""},
              {"cursor", "ID", "the page after this job (from the previous page)", {}, ""}},
             service_options({"json", "table"})),
        "ehatune list --status running"},
       list_command},
  };
}

/// Edit distance with transpositions (optimal string alignment), for "did you mean".
std::size_t distance(const std::string& a, const std::string& b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[a.size()][b.size()];
}

/// The closest of `names` to `word` when it is close enough to be a typo (or a prefix of one).
std::optional<std::string> closest(const std::string& word, const std::vector<std::string>& names) {
  std::optional<std::string> best;
  std::size_t best_distance = 0;
  for (const std::string& n : names) {
    const std::size_t d = n.starts_with(word) && word.size() >= 2 ? 1 : distance(word, n);
    if (!best || d < best_distance) {
      best = n;
      best_distance = d;
    }
  }
  const std::size_t tolerance = word.size() <= 3 ? 1 : (word.size() <= 7 ? 2 : 3);
  if (best && best_distance <= tolerance) return best;
  return std::nullopt;
}

/// `text` broken into lines of at most `width` characters at spaces.
std::string wrap(const std::string& text, std::size_t width) {
  std::istringstream words(text);
  std::string out, line, word;
  while (words >> word) {
    if (!line.empty() && line.size() + 1 + word.size() > width) {
      out += line + "\n";
      line.clear();
    }
    line += (line.empty() ? "" : " ") + word;
  }
  return out + line;
}

class Formatter : public CLI::Formatter {
 public:
  explicit Formatter(std::size_t width = 16) {
    label("Usage", "usage");
    label("OPTIONS", "options");
    label("SUBCOMMAND", "COMMAND");
    label("SUBCOMMANDS", "Commands");
    column_width(width);
  }
};

/// The parser: the top-level app and one subcommand per command, with the storage CLI11 parses
/// into.
struct Parser {
  CLI::App app{
      "Tunes PID and sliding-mode position controllers of an electro-hydraulic actuator "
      "by PSO.",
      "ehatune"};
  std::vector<Command> table = commands();
  std::map<std::string, std::map<std::string, std::string>> values;  // command -> option -> value
  std::map<std::string, std::vector<std::string>> positional;        // command -> values
  std::string help_topic;
  std::string completion_shell;
  std::string completion_file;

  Parser() {
    app.formatter(std::make_shared<Formatter>());
    app.set_version_flag("--version", std::string(version_text()), "print the version and exit");
    app.set_help_flag("-h,--help", "print this help and exit");
    app.require_subcommand(0, 1);
    app.footer(
        "Run `ehatune help COMMAND` or `ehatune COMMAND --help` for a command's options and an "
        "example.\nSPEC.json may be - for standard input; `{}` is the paper job.\nExit codes: 0 "
        "done, 1 job or simulation failed or cancelled, 2 bad usage or bad spec,\n3 server "
        "unreachable (or unable to serve: 429, 5xx), 130 detached from a job by Ctrl-C.");
    for (const Command& c : table) add(c.spec);
    CLI::App* help = app.add_subcommand("help", "the help of a command");
    help->group("Other");
    help->add_option("COMMAND", help_topic, "a command")->type_name("");
    help->footer("Example:\n  ehatune help tune");
    CLI::App* completion =
        app.add_subcommand("completion", "print the bash or zsh completion script");
    completion->group("Other");
    completion->add_option("SHELL", completion_shell, "bash or zsh")
        ->required()
        ->check(CLI::IsMember({"bash", "zsh"}));
    completion->add_option("--file", completion_file, "write it to FILE instead");
    completion->footer(
        "cmake --install puts them in share/bash-completion/completions/ehatune and "
        "share/zsh/site-functions/_ehatune.\nExample:\n  source <(ehatune completion bash)");
  }

  void add(const CommandSpec& c) {
    CLI::App* sub = app.add_subcommand(c.name, c.summary);
    sub->group(c.group);
    sub->formatter(std::make_shared<Formatter>(30));
    // CLI11 lists a command with its description: the summary there, the details in the footer.
    sub->footer((c.details.empty() ? "" : wrap(c.details, 78) + "\n\n") + "Example:\n  " +
                c.example);
    auto& vals = values[c.name];
    auto& pos = positional[c.name];
    pos.resize(c.positional.size());
    for (std::size_t i = 0; i < c.positional.size(); ++i) {
      CLI::Option* o = sub->add_option(c.positional[i].name, pos[i], c.positional[i].help);
      o->type_name("");
      if (c.positional[i].required) o->required();
    }
    for (const OptionSpec& o : c.options) {
      CLI::Option* opt = nullptr;
      if (o.value_name.empty()) {
        opt = sub->add_flag("--" + o.name, o.help);
      } else {
        opt = sub->add_option("--" + o.name, vals[o.name], o.help)->type_name(o.value_name);
        // The value name lists the choices already ("json|table").
        if (!o.choices.empty()) opt->check(CLI::IsMember(o.choices).description(""));
      }
      if (!o.group.empty()) opt->group(o.group);
    }
  }

  [[nodiscard]] Arguments arguments(const CLI::App& sub) const {
    std::set<std::string> flags;
    std::map<std::string, std::string> options;
    std::vector<std::string> pos;
    const std::string& name = sub.get_name();
    for (const CLI::Option* o : sub.get_options()) {
      if (o->count() == 0 || o == sub.get_help_ptr()) continue;
      if (o->get_positional()) {
        pos.push_back(o->as<std::string>());
      } else {
        // Options with a value parse into `values`; flags have no storage there.
        const std::string& key = o->get_lnames().at(0);
        const auto& given = values.at(name);
        if (const auto it = given.find(key); it != given.end()) {
          options[key] = it->second;
        } else {
          flags.insert(key);
        }
      }
    }
    return Arguments(std::move(flags), std::move(options), std::move(pos));
  }

  [[nodiscard]] const Command* find(const std::string& name) const {
    for (const Command& c : table)
      if (c.spec.name == name) return &c;
    return nullptr;
  }

  [[nodiscard]] std::vector<std::string> command_names() const {
    std::vector<std::string> names;
    for (const CLI::App* s : app.get_subcommands({})) names.push_back(s->get_name());
    return names;
  }

  /// "usage: ehatune tune [options] SPEC.json" and where the rest is.
  [[nodiscard]] std::string usage(const CLI::App* sub) const {
    const Formatter f;
    if (sub == nullptr) return f.make_usage(&app, "ehatune") + "Run `ehatune --help` for more.\n";
    return f.make_usage(sub, "ehatune " + sub->get_name()) + "Run `ehatune " + sub->get_name() +
           " --help` for its options and an example.\n";
  }
};

/// For an "arguments were not expected" error: "did you mean --threads?" for each unknown
/// option close to one of the command's.
std::string option_suggestions(const CLI::App& sub, const std::vector<std::string>& extras) {
  std::vector<std::string> names;
  for (const CLI::Option* o : sub.get_options()) {
    for (const std::string& l : o->get_lnames()) names.push_back(l);
  }
  std::string out;
  for (const std::string& e : extras) {
    if (!e.starts_with("--")) continue;
    std::string word =
        e.substr(2, e.find('=') == std::string::npos ? std::string::npos : e.find('=') - 2);
    if (const auto c = closest(word, names)) out += "  did you mean --" + *c + "?\n";
  }
  return out;
}

}  // namespace

std::vector<CommandSpec> command_specs() {
  std::vector<CommandSpec> out;
  for (const Command& c : commands()) out.push_back(c.spec);
  return out;
}

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  Parser p;
  if (args.empty()) {
    err << p.app.help();
    return kExitBadUsage;
  }
  // An unknown command: say so with the closest one (CLI11 would only list it as unexpected).
  if (!args[0].starts_with("-")) {
    const std::vector<std::string> names = p.command_names();
    if (std::find(names.begin(), names.end(), args[0]) == names.end()) {
      err << "ehatune: unknown command \"" << args[0] << "\"\n";
      if (const auto c = closest(args[0], names)) err << "  did you mean `ehatune " << *c << "`?\n";
      err << p.usage(nullptr);
      return kExitBadUsage;
    }
  }
  // CLI11 wants argv order reversed in a vector.
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  try {
    p.app.parse(reversed);
  } catch (const CLI::CallForHelp&) {
    out << p.app.help();
    return kExitOk;
  } catch (const CLI::CallForAllHelp&) {
    out << p.app.help("", CLI::AppFormatMode::All);
    return kExitOk;
  } catch (const CLI::CallForVersion& e) {
    out << e.what() << "\n";
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    const std::vector<CLI::App*> parsed = p.app.get_subcommands();
    const CLI::App* sub = parsed.empty() ? nullptr : parsed.front();
    err << "ehatune" << (sub ? " " + sub->get_name() : "") << ": " << e.what() << "\n";
    if (sub != nullptr && dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr) {
      err << option_suggestions(*sub, sub->remaining());
    }
    err << p.usage(sub);
    return kExitBadUsage;
  }
  const std::vector<CLI::App*> parsed = p.app.get_subcommands();
  if (parsed.empty()) {
    err << p.app.help();
    return kExitBadUsage;
  }
  const CLI::App& sub = *parsed.front();
  const std::string& name = sub.get_name();
  if (name == "help") {
    if (p.help_topic.empty()) {
      // The top-level help (app.help() would show the selected command's, help's own).
      out << p.app.get_formatter()->make_help(&p.app, "ehatune", CLI::AppFormatMode::Normal);
      return kExitOk;
    }
    const std::vector<std::string> names = p.command_names();
    if (std::find(names.begin(), names.end(), p.help_topic) == names.end()) {
      err << "ehatune help: unknown command \"" << p.help_topic << "\"\n";
      if (const auto c = closest(p.help_topic, names)) {
        err << "  did you mean `ehatune help " << *c << "`?\n";
      }
      err << p.usage(nullptr);
      return kExitBadUsage;
    }
    out << p.app.get_subcommand(p.help_topic)->help("ehatune");
    return kExitOk;
  }
  if (name == "completion") {
    const std::vector<CommandSpec> specs = command_specs();
    const std::string script =
        p.completion_shell == "bash" ? bash_completion(specs) : zsh_completion(specs);
    if (p.completion_file.empty()) {
      out << script;
      return kExitOk;
    }
    std::ofstream file(p.completion_file, std::ios::binary | std::ios::trunc);
    file << script;
    if (!file.flush()) {
      err << "ehatune completion: cannot write " << p.completion_file << "\n";
      return kExitBadUsage;
    }
    return kExitOk;
  }
  const Command* command = p.find(name);
  try {
    return command->handler(p.arguments(sub), out, err);
  } catch (const UsageError& e) {
    err << "ehatune " << name << ": " << e.what() << "\n" << p.usage(&sub);
    return kExitBadUsage;
  } catch (const wire::SpecError& e) {
    err << "ehatune " << name << ": bad spec: " << e.what() << "\n";
    return kExitBadUsage;
  } catch (const std::invalid_argument& e) {
    err << "ehatune " << name << ": " << e.what() << "\n";
    return kExitBadUsage;
  }
}

}  // namespace ehatune::cli
