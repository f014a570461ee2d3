// Back end of the reward JIT: optimisation pipeline, IR scan (sandbox layer 3), object emission.
#include <llvm/ADT/StringMap.h>
#include <llvm/Analysis/LoopInfo.h>
#include <llvm/Analysis/TargetLibraryInfo.h>
#include <llvm/Config/llvm-config.h>
#include <llvm/IR/Dominators.h>
#include <llvm/IR/InlineAsm.h>
#include <llvm/IR/Instructions.h>
#include <llvm/IR/LLVMContext.h>
#include <llvm/IR/LegacyPassManager.h>
#include <llvm/IR/Module.h>
#include <llvm/IR/Verifier.h>
#include <llvm/MC/TargetRegistry.h>
#include <llvm/Passes/PassBuilder.h>
#include <llvm/Support/TargetSelect.h>
#include <llvm/Support/raw_ostream.h>
#include <llvm/Target/TargetMachine.h>
#include <llvm/Target/TargetOptions.h>
#include <llvm/TargetParser/Host.h>
#include <llvm/Transforms/Utils/Cloning.h>
#include <llvm/Transforms/Utils/LoopUtils.h>

#include <algorithm>
#include <mutex>
#include <set>

#include "jit/frontend.h"
#include "kernels/codegen.h"

namespace curricullm::jit {

namespace {

constexpr const char* kTriple = "x86_64-pc-linux-gnu";
// LLVM 16 does not know this host's CPU (getHostCPUName() is "generic"), so code is compiled
// for the baseline cpu plus every feature the host reports.
constexpr const char* kCpu = "x86-64";

struct HostTarget {
  std::vector<std::string> flags;  // "+avx512f", "-amx-tile", ... sorted
  std::string features;            // comma-joined flags
  bool avx512f = false;
};

const HostTarget& host_target() {
  static const HostTarget host = [] {
    HostTarget h;
    llvm::StringMap<bool> features;
    llvm::sys::getHostCPUFeatures(features);
    for (auto& f : features) h.flags.push_back((f.second ? "+" : "-") + f.first().str());
    std::sort(h.flags.begin(), h.flags.end());
    for (const std::string& f : h.flags) h.features += (h.features.empty() ? "" : ",") + f;
    auto it = features.find("avx512f");
    h.avx512f = it != features.end() && it->second;
    return h;
  }();
  return host;
}

std::unique_ptr<llvm::TargetMachine> make_target_machine() {
  std::string error;
  const llvm::Target* target = llvm::TargetRegistry::lookupTarget(kTriple, error);
  if (!target) return nullptr;
  llvm::TargetOptions options;
  options.AllowFPOpFusion = llvm::FPOpFusion::Strict;  // -ffp-contract=off
  return std::unique_ptr<llvm::TargetMachine>(
      target->createTargetMachine(kTriple, kCpu, host_target().features, options, llvm::Reloc::PIC_,
                                  llvm::CodeModel::Small, llvm::CodeGenOpt::Aggressive));
}

// libmvec's AVX-512 (16-lane) variants, which LLVM 16's libmvec table lacks.
void add_avx512_libmvec(llvm::TargetLibraryInfoImpl& tli) {
  const llvm::ElementCount vf16 = llvm::ElementCount::getFixed(16);
  static const llvm::VecDesc table[] = {
      {"expf", "_ZGVeN16v_expf", vf16},  {"llvm.exp.f32", "_ZGVeN16v_expf", vf16},
      {"logf", "_ZGVeN16v_logf", vf16},  {"llvm.log.f32", "_ZGVeN16v_logf", vf16},
      {"sinf", "_ZGVeN16v_sinf", vf16},  {"llvm.sin.f32", "_ZGVeN16v_sinf", vf16},
      {"cosf", "_ZGVeN16v_cosf", vf16},  {"llvm.cos.f32", "_ZGVeN16v_cosf", vf16},
      {"powf", "_ZGVeN16vv_powf", vf16}, {"llvm.pow.f32", "_ZGVeN16vv_powf", vf16},
  };
  tli.addVectorizableFunctions(table);
}

// Four vectors per iteration of the env loop. LLVM's cost model picks one because the loop holds
// a pointer per schema column (more than there are registers), but the spilled pointers are then
// reloaded for every vector; with four vectors per reload the Basic Locomotion kernel runs ~1.2x
// faster at N = 4096 (+5-10% for ant_human) and breaks even with one at N = 64 (the batch's
// default block). Set on the generated row loop only (kernels/codegen.h; its one loop before
// inlining); the user's own loops keep LLVM's choice.
constexpr int kEnvLoopInterleave = 4;

void set_env_loop_interleave(llvm::Module& module) {
  // Internal linkage: clang mangles the C-named static function, so match the name inside.
  const std::string rows = kernel_rows_symbol(kKernelSymbol);
  llvm::Function* kernel = nullptr;
  for (llvm::Function& f : module)
    if (!f.isDeclaration() && f.getName().contains(rows)) kernel = &f;
  if (!kernel) return;
  llvm::DominatorTree dominators(*kernel);
  llvm::LoopInfo loops(dominators);
  for (llvm::Loop* loop : loops)
    llvm::addStringMetadataToLoop(loop, "llvm.loop.interleave.count", kEnvLoopInterleave);
}

void optimize(llvm::Module& module, llvm::TargetMachine& tm, bool use_libmvec) {
  set_env_loop_interleave(module);
  llvm::PipelineTuningOptions tuning;
  tuning.LoopVectorization = true;
  tuning.SLPVectorization = true;
  tuning.LoopInterleaving = true;
  tuning.LoopUnrolling = true;
  llvm::PassBuilder builder(&tm, tuning);
  llvm::LoopAnalysisManager lam;
  llvm::FunctionAnalysisManager fam;
  llvm::CGSCCAnalysisManager cgam;
  llvm::ModuleAnalysisManager mam;
  llvm::Triple triple(module.getTargetTriple());
  llvm::TargetLibraryInfoImpl tli(triple);
  if (use_libmvec) {
    tli.addVectorizableFunctionsFromVecLib(llvm::TargetLibraryInfoImpl::LIBMVEC_X86, triple);
    if (host_target().avx512f) add_avx512_libmvec(tli);
  }
  fam.registerPass([&] { return llvm::TargetLibraryAnalysis(tli); });
  builder.registerModuleAnalyses(mam);
  builder.registerCGSCCAnalyses(cgam);
  builder.registerFunctionAnalyses(fam);
  builder.registerLoopAnalyses(lam);
  builder.crossRegisterProxies(lam, fam, cgam, mam);
  llvm::ModulePassManager passes =
      builder.buildPerModuleDefaultPipeline(llvm::OptimizationLevel::O3);
  passes.run(module, mam);
}

// Intrinsics that lower to instructions (or to allow-listed math calls).
bool is_allowed_intrinsic(llvm::StringRef name) {
  static const char* prefixes[] = {"llvm.fabs.",
                                   "llvm.sqrt.",
                                   "llvm.exp.",
                                   "llvm.exp2.",
                                   "llvm.log.",
                                   "llvm.log2.",
                                   "llvm.log10.",
                                   "llvm.sin.",
                                   "llvm.cos.",
                                   "llvm.pow.",
                                   "llvm.powi.",
                                   "llvm.minnum.",
                                   "llvm.maxnum.",
                                   "llvm.minimum.",
                                   "llvm.maximum.",
                                   "llvm.copysign.",
                                   "llvm.floor.",
                                   "llvm.ceil.",
                                   "llvm.round.",
                                   "llvm.roundeven.",
                                   "llvm.trunc.",
                                   "llvm.rint.",
                                   "llvm.nearbyint.",
                                   "llvm.fma.",
                                   "llvm.fmuladd.",
                                   "llvm.lifetime.",
                                   "llvm.memcpy.",
                                   "llvm.memset.",
                                   "llvm.memmove.",
                                   "llvm.assume",
                                   "llvm.experimental.noalias.scope.decl",
                                   "llvm.vector.reduce.",
                                   "llvm.smax.",
                                   "llvm.smin.",
                                   "llvm.umax.",
                                   "llvm.umin.",
                                   "llvm.abs.",
                                   "llvm.ctpop.",
                                   "llvm.ctlz.",
                                   "llvm.cttz.",
                                   "llvm.masked.load.",
                                   "llvm.masked.store.",
                                   "llvm.masked.gather.",
                                   "llvm.fshl.",
                                   "llvm.fshr.",
                                   "llvm.is.fpclass.",
                                   "llvm.expect.",
                                   "llvm.sadd.with.overflow.",
                                   "llvm.ssub.with.overflow.",
                                   "llvm.smul.with.overflow.",
                                   "llvm.uadd.with.overflow.",
                                   "llvm.usub.with.overflow.",
                                   "llvm.umul.with.overflow.",
                                   "llvm.lrint.",
                                   "llvm.llrint.",
                                   "llvm.lround.",
                                   "llvm.llround.",
                                   "llvm.bswap.",
                                   "llvm.bitreverse.",
                                   "llvm.fptosi.sat.",
                                   "llvm.fptoui.sat.",
                                   "llvm.dbg."};
  for (const char* p : prefixes)
    if (name.startswith(p)) return true;
  return false;
}

// Sandbox layer 3: what the optimised module may refer to. Positions are unknown at this level,
// so errors name the symbol.
std::string scan_module(const llvm::Module& module) {
  std::set<std::string> errors;
  const std::string prefix = std::string(kSnippetName) + ": error: ";
  if (!module.getModuleInlineAsm().empty())
    errors.insert(prefix + "inline assembly is not allowed");
  if (!module.alias_empty() || !module.ifunc_empty())
    errors.insert(prefix + "aliases and ifuncs are not allowed");
  for (const llvm::GlobalVariable& g : module.globals()) {
    std::string name = g.getName().str();
    if (name == "llvm.global_ctors" || name == "llvm.global_dtors")
      errors.insert(prefix + "static constructors and destructors are not allowed");
    else if (g.isDeclaration())
      errors.insert(prefix + "the kernel refers to the external variable '" + name +
                    "', which is not allowed");
    else if (!g.isConstant() && name.rfind("llvm.", 0) != 0)
      errors.insert(prefix + "mutable global variable '" + name + "' is not allowed");
    if (g.hasSection() && name.rfind("llvm.", 0) != 0)
      errors.insert(prefix + "section placement of '" + name + "' is not allowed");
  }
  for (const llvm::Function& f : module) {
    std::string name = f.getName().str();
    if (f.hasSection())
      errors.insert(prefix + "section placement of '" + name + "' is not allowed");
    if (f.isDeclaration() && !f.use_empty()) {
      if (f.isIntrinsic()) {
        if (!is_allowed_intrinsic(f.getName()))
          errors.insert(prefix + "the intrinsic '" + name + "' is not allowed");
      } else if (!is_allowed_external_function(name)) {
        errors.insert(prefix + "the kernel calls the external function '" + name +
                      "', which is not allowed (only the reward API's math functions)");
      }
    }
    for (const llvm::BasicBlock& block : f)
      for (const llvm::Instruction& inst : block)
        if (auto* call = llvm::dyn_cast<llvm::CallBase>(&inst); call && call->isInlineAsm())
          errors.insert(prefix + "inline assembly is not allowed");
  }
  std::string out;
  for (const std::string& e : errors) out += e + "\n";
  return out;
}

bool emit(llvm::Module& module, llvm::TargetMachine& tm, llvm::CodeGenFileType type,
          std::string& out) {
  llvm::SmallVector<char, 0> buffer;
  llvm::raw_svector_ostream stream(buffer);
  llvm::legacy::PassManager passes;
  if (tm.addPassesToEmitFile(passes, stream, nullptr, type)) return false;
  passes.run(module);
  out.assign(buffer.begin(), buffer.end());
  return true;
}

}  // namespace

void initialize_llvm() {
  static std::once_flag once;
  std::call_once(once, [] {
    llvm::InitializeNativeTarget();
    llvm::InitializeNativeTargetAsmPrinter();
    llvm::InitializeNativeTargetAsmParser();
    host_target();
    frontend_arguments();
  });
}

const std::string& host_cpu_name() {
  static const std::string name = kCpu;
  return name;
}

const std::vector<std::string>& host_feature_flags() {
  return host_target().flags;
}

bool host_has_avx512f() {
  return host_target().avx512f;
}

const std::string& host_target_description() {
  static const std::string text = std::string(kCpu) + " " + host_target().features;
  return text;
}

const std::string& compiler_fingerprint() {
  static const std::string text = [] {
    std::string s = "llvm " LLVM_VERSION_STRING "; sandbox " + std::to_string(kSandboxVersion) +
                    "; pipeline O3 loop+slp vectorize, env loop interleave " +
                    std::to_string(kEnvLoopInterleave) + ", libmvec";
    s += host_target().avx512f ? "+avx512" : "";
    s += "; cc1";
    for (const std::string& a : frontend_arguments()) s += " " + a;
    return s;
  }();
  return text;
}

CompilerOutput compile_translation_unit(const CompileRequest& request) {
  initialize_llvm();

  CompilerOutput out;
  llvm::LLVMContext context;
  std::unique_ptr<llvm::Module> module = run_frontend(request, context, out.diagnostics);
  if (!module) return out;
  std::unique_ptr<llvm::TargetMachine> tm = make_target_machine();
  if (!tm) {
    out.diagnostics = "reward.cpp: error: internal: no x86-64 target in this LLVM\n";
    return out;
  }
  module->setDataLayout(tm->createDataLayout());
  module->setTargetTriple(kTriple);
  optimize(*module, *tm, request.use_libmvec);
  if (request.layers.ir_scan) {
    std::string scan = scan_module(*module);
    if (!scan.empty()) {
      out.diagnostics = scan;
      return out;
    }
  }
  if (llvm::verifyModule(*module, nullptr)) {
    out.diagnostics = "reward.cpp: error: internal: the optimised module is invalid\n";
    return out;
  }
  if (request.want_listing) {
    llvm::raw_string_ostream ir(out.optimized_ir);
    module->print(ir, nullptr);
    ir.flush();
    std::unique_ptr<llvm::Module> copy = llvm::CloneModule(*module);
    std::unique_ptr<llvm::TargetMachine> asm_tm = make_target_machine();
    emit(*copy, *asm_tm, llvm::CGFT_AssemblyFile, out.assembly);
  }
  if (!emit(*module, *tm, llvm::CGFT_ObjectFile, out.object)) {
    out.diagnostics = "reward.cpp: error: internal: cannot emit an object file\n";
    return out;
  }
  out.ok = true;
  return out;
}

}  // namespace curricullm::jit
