#include "jit/frontend.h"

#include <clang/Basic/Diagnostic.h>
#include <clang/Basic/DiagnosticOptions.h>
#include <clang/Basic/SourceManager.h>
#include <clang/CodeGen/CodeGenAction.h>
#include <clang/Frontend/CompilerInstance.h>
#include <clang/Frontend/CompilerInvocation.h>
#include <clang/Frontend/MultiplexConsumer.h>
#include <clang/Sema/SemaDiagnostic.h>
#include <llvm/IR/LLVMContext.h>
#include <llvm/IR/Module.h>
#include <llvm/Support/MemoryBuffer.h>
#include <llvm/Support/VirtualFileSystem.h>

#include "jit/sandbox_ast.h"
#include "kernels/codegen.h"

namespace curricullm::jit {

namespace {

constexpr const char* kMainPath = "/sandbox/kernel.cpp";
constexpr const char* kHeaderPath = "/sandbox/reward_api.h";
constexpr size_t kMaxDiagnosticLines = 20;

std::vector<std::string> make_frontend_arguments() {
  std::vector<std::string> args = {
      "-triple", "x86_64-pc-linux-gnu", "-x", "c++", "-std=c++20",
      // Optimisation level 3 for the attributes; the back end runs the pipeline itself.
      "-O3", "-disable-llvm-passes", "-vectorize-loops", "-vectorize-slp",
      // The AOT twins' floating-point rules: no FMA contraction, no errno, no fast-math.
      "-ffp-contract=off", "-fveclib=libmvec", "-fno-rtti", "-mrelocation-model", "pic",
      // Signed overflow wraps (defined, and the same in the AOT twins) instead of being UB.
      "-fwrapv", "-pic-level", "2", "-mframe-pointer=none",
      // Sandbox: no include directory exists besides the in-memory /sandbox.
      "-nostdsysteminc", "-nobuiltininc", "-w", "-ferror-limit", "20", "-fno-caret-diagnostics",
      "-target-cpu", host_cpu_name()};
  for (const std::string& f : host_feature_flags()) {
    args.push_back("-target-feature");
    args.push_back(f);
  }
  if (host_has_avx512f()) args.push_back("-mprefer-vector-width=512");
  return args;
}

const char* level_label(clang::DiagnosticsEngine::Level level) {
  switch (level) {
    case clang::DiagnosticsEngine::Note:
      return "note";
    case clang::DiagnosticsEngine::Remark:
      return "remark";
    case clang::DiagnosticsEngine::Warning:
      return "warning";
    case clang::DiagnosticsEngine::Error:
      return "error";
    case clang::DiagnosticsEngine::Fatal:
      return "fatal error";
    default:
      return "note";
  }
}

// Renders diagnostics for the LLM: positions inside the snippet become reward.cpp:L:C (the
// translation unit has `#line 1 "reward.cpp"` before the snippet), header positions keep
// reward_api.h:L:C, and errors inside the generated wrapper are summarised in one line.
class SnippetDiagnostics : public clang::DiagnosticConsumer {
 public:
  SnippetDiagnostics(SnippetRange range, const SandboxFindings& findings)
      : range_(range), findings_(findings) {}

  void HandleDiagnostic(clang::DiagnosticsEngine::Level level,
                        const clang::Diagnostic& info) override {
    clang::DiagnosticConsumer::HandleDiagnostic(level, info);
    // throw/try are reported by the sandbox checker with its own message.
    if (info.getID() == clang::diag::err_exceptions_disabled) return;
    llvm::SmallString<256> message;
    info.FormatDiagnostic(message);
    std::string text = std::string(level_label(level)) + ": " + message.str().str();
    if (!info.hasSourceManager() || info.getLocation().isInvalid()) {
      add(std::string(kSnippetName) + ": " + text);
      return;
    }
    const clang::SourceManager& sm = info.getSourceManager();
    clang::SourceLocation loc = sm.getExpansionLoc(info.getLocation());
    clang::FileID file = sm.getFileID(loc);
    unsigned offset = sm.getFileOffset(loc);
    clang::PresumedLoc p = sm.getPresumedLoc(loc);
    if (file == sm.getMainFileID()) {
      if (offset >= range_.begin && offset <= range_.end && p.isValid()) {
        add(std::string(kSnippetName) + ":" + std::to_string(p.getLine()) + ":" +
            std::to_string(p.getColumn()) + ": " + text);
      } else if (level >= clang::DiagnosticsEngine::Error) {
        wrapper_errors_.push_back(message.str().str());
      }
      return;  // notes pointing into generated code help nobody
    }
    if (p.isValid()) {
      std::string name = p.getFilename();
      name = name.substr(name.find_last_of('/') + 1);
      add(name + ":" + std::to_string(p.getLine()) + ":" + std::to_string(p.getColumn()) + ": " +
          text);
    }
  }

  std::string text() const {
    std::string out;
    for (const std::string& line : lines_) out += line + "\n";
    if (!wrapper_errors_.empty() && !findings_.reward_function_reported) {
      out += std::string(kSnippetName) +
             ": error: the kernel loop generated around the snippet does not compile (" +
             wrapper_errors_.front() +
             "): define 'float reward_curriculum(const State& s)' at file scope and close every "
             "brace, parenthesis and comment\n";
    }
    if (dropped_ > 0) out += "(" + std::to_string(dropped_) + " more diagnostics not shown)\n";
    return out;
  }

 private:
  void add(std::string line) {
    if (lines_.size() < kMaxDiagnosticLines)
      lines_.push_back(std::move(line));
    else
      ++dropped_;
  }

  SnippetRange range_;
  const SandboxFindings& findings_;
  std::vector<std::string> lines_;
  std::vector<std::string> wrapper_errors_;
  int dropped_ = 0;
};

// EmitLLVMOnlyAction with the sandbox checker in front of code generation: the checker runs at
// the end of the translation unit, before the code generator releases the module, so any
// sandbox error leaves no module.
class SandboxedEmitLLVM : public clang::EmitLLVMOnlyAction {
 public:
  SandboxedEmitLLVM(llvm::LLVMContext* context, const CompileRequest& request,
                    SandboxFindings& findings)
      : clang::EmitLLVMOnlyAction(context), request_(request), findings_(findings) {}

 protected:
  std::unique_ptr<clang::ASTConsumer> CreateASTConsumer(clang::CompilerInstance& ci,
                                                        llvm::StringRef file) override {
    std::unique_ptr<clang::ASTConsumer> codegen =
        clang::EmitLLVMOnlyAction::CreateASTConsumer(ci, file);
    if (!request_.layers.preprocessor_and_ast_checks || !codegen) return codegen;
    std::vector<std::unique_ptr<clang::ASTConsumer>> consumers;
    consumers.push_back(make_sandbox_checker(
        ci, SnippetRange{request_.snippet_begin, request_.snippet_end}, findings_));
    consumers.push_back(std::move(codegen));
    return std::make_unique<clang::MultiplexConsumer>(std::move(consumers));
  }

 private:
  const CompileRequest& request_;
  SandboxFindings& findings_;
};

}  // namespace

const std::vector<std::string>& frontend_arguments() {
  static const std::vector<std::string> args = make_frontend_arguments();
  return args;
}

std::unique_ptr<llvm::Module> run_frontend(const CompileRequest& request,
                                           llvm::LLVMContext& context, std::string& diagnostics) {
  SandboxFindings findings;
  SnippetDiagnostics renderer(SnippetRange{request.snippet_begin, request.snippet_end}, findings);

  // The whole file system clang sees.
  llvm::IntrusiveRefCntPtr<llvm::vfs::InMemoryFileSystem> fs(new llvm::vfs::InMemoryFileSystem);
  fs->setCurrentWorkingDirectory("/sandbox");
  fs->addFile(kMainPath, 0, llvm::MemoryBuffer::getMemBufferCopy(request.translation_unit));
  fs->addFile(kHeaderPath, 0, llvm::MemoryBuffer::getMemBufferCopy(reward_api_header_text()));

  std::vector<const char*> argv;
  for (const std::string& a : frontend_arguments()) argv.push_back(a.c_str());
  argv.push_back(kMainPath);

  auto invocation = std::make_shared<clang::CompilerInvocation>();
  {
    llvm::IntrusiveRefCntPtr<clang::DiagnosticIDs> ids(new clang::DiagnosticIDs);
    llvm::IntrusiveRefCntPtr<clang::DiagnosticOptions> opts(new clang::DiagnosticOptions);
    clang::DiagnosticsEngine arg_diags(ids, opts, &renderer, /*ShouldOwnClient=*/false);
    if (!clang::CompilerInvocation::CreateFromArgs(*invocation, argv, arg_diags)) {
      diagnostics = "reward.cpp: error: internal: bad compiler arguments\n" + renderer.text();
      return nullptr;
    }
  }
  clang::CompilerInstance ci;
  ci.setInvocation(invocation);
  ci.createDiagnostics(&renderer, /*ShouldOwnClient=*/false);
  ci.createFileManager(fs);
  ci.createSourceManager(ci.getFileManager());

  SandboxedEmitLLVM action(&context, request, findings);
  bool ok = ci.ExecuteAction(action);
  std::unique_ptr<llvm::Module> module = action.takeModule();
  diagnostics = renderer.text();
  if (!ok || !module || ci.getDiagnostics().hasErrorOccurred()) {
    if (diagnostics.empty()) diagnostics = "reward.cpp: error: the snippet does not compile\n";
    return nullptr;
  }
  return module;
}

}  // namespace curricullm::jit
