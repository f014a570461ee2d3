#include "jit/orc_host.h"

#include <dlfcn.h>

#include <llvm/ExecutionEngine/Orc/LLJIT.h>
#include <llvm/Support/Error.h>
#include <llvm/Support/MemoryBuffer.h>

#include <atomic>
#include <mutex>
#include <stdexcept>
#include <vector>

#include "jit/compiler.h"
#include "jit/subprocess.h"

namespace curricullm::jit {

namespace {

class OrcHost {
 public:
  OrcHost() {
    initialize_llvm();
    std::lock_guard<std::mutex> no_fork(fork_mutex());
    // The vector math variants (_ZGVeN16v_expf, ...) live in libmvec, which a C++ program does
    // not load by itself.
    libmvec_ = dlopen("libmvec.so.1", RTLD_NOW | RTLD_GLOBAL);
    auto jit =
        llvm::orc::LLJITBuilder().setPlatformSetUp(llvm::orc::setUpInactivePlatform).create();
    if (!jit)
      throw std::runtime_error("cannot start the ORC JIT: " + llvm::toString(jit.takeError()));
    jit_ = std::move(*jit);
    jit_->getExecutionSession().setErrorReporter([this](llvm::Error e) {
      std::string message = llvm::toString(std::move(e));
      std::lock_guard<std::mutex> lock(errors_mutex_);
      errors_.push_back(message);
    });
    define_allowed_symbols();
  }

  LinkedKernel link(std::string_view object) {
    std::lock_guard<std::mutex> lock(link_mutex_);
    std::lock_guard<std::mutex> no_fork(fork_mutex());
    {
      std::lock_guard<std::mutex> errors_lock(errors_mutex_);
      errors_.clear();
    }
    LinkedKernel out;
    llvm::orc::ExecutionSession& es = jit_->getExecutionSession();
    llvm::orc::JITDylib& jd = es.createBareJITDylib("kernel_" + std::to_string(next_id_++));
    jd.addToLinkOrder(*allowed_);
    auto buffer = llvm::MemoryBuffer::getMemBufferCopy(
        llvm::StringRef(object.data(), object.size()), "reward_kernel.o");
    llvm::Error added = jit_->addObjectFile(jd, std::move(buffer));
    if (added) {
      out.diagnostics =
          failure("cannot load the kernel object: " + llvm::toString(std::move(added)));
      remove(jd);
      return out;
    }
    auto address = jit_->lookup(jd, kKernelSymbol);
    if (!address) {
      out.diagnostics = failure(llvm::toString(address.takeError()));
      remove(jd);
      return out;
    }
    out.fn = address->toPtr<RewardKernelFn>();
    struct Handle {
      OrcHost* host;
      llvm::orc::JITDylib* jd;
    };
    out.owner = std::shared_ptr<const void>(new Handle{this, &jd}, [](const void* p) {
      auto* h = static_cast<const Handle*>(p);
      {
        std::lock_guard<std::mutex> lock(h->host->link_mutex_);
        std::lock_guard<std::mutex> no_fork(fork_mutex());
        h->host->remove(*h->jd);
      }
      delete h;
    });
    return out;
  }

 private:
  void define_allowed_symbols() {
    llvm::orc::ExecutionSession& es = jit_->getExecutionSession();
    allowed_ = &es.createBareJITDylib("curricullm_allowed_symbols");
    llvm::orc::SymbolMap symbols;
    for (const std::string& name : allowed_external_functions()) {
      void* address = dlsym(RTLD_DEFAULT, name.c_str());
      if (!address && libmvec_) address = dlsym(libmvec_, name.c_str());
      if (!address) continue;  // e.g. the AVX-512 variants on an older glibc
      symbols[es.intern(name)] =
          llvm::JITEvaluatedSymbol(llvm::pointerToJITTargetAddress(address),
                                   llvm::JITSymbolFlags::Exported | llvm::JITSymbolFlags::Callable);
    }
    if (llvm::Error e = allowed_->define(llvm::orc::absoluteSymbols(std::move(symbols))))
      throw std::runtime_error("cannot define the JIT allow-list: " + llvm::toString(std::move(e)));
  }

  // Explains a link failure; names symbols outside the allow-list.
  std::string failure(std::string message) {
    std::vector<std::string> reported;
    {
      std::lock_guard<std::mutex> lock(errors_mutex_);
      reported.swap(errors_);
    }
    std::string all = message;
    for (const std::string& r : reported) all += "; " + r;
    size_t p = all.find("Symbols not found: [ ");
    if (p != std::string::npos) {
      size_t q = all.find(" ]", p);
      std::string names =
          all.substr(p + 21, q == std::string::npos ? std::string::npos : q - p - 21);
      return std::string(kSnippetName) + ": error: the kernel refers to " + names +
             ", which is not in the JIT allow-list (only the reward API's math functions)\n";
    }
    return std::string(kSnippetName) + ": error: the kernel does not link: " + all + "\n";
  }

  void remove(llvm::orc::JITDylib& jd) {
    if (llvm::Error e = jit_->getExecutionSession().removeJITDylib(jd))
      llvm::consumeError(std::move(e));  // nothing to report to: the kernel is gone either way
  }

  std::unique_ptr<llvm::orc::LLJIT> jit_;
  llvm::orc::JITDylib* allowed_ = nullptr;
  void* libmvec_ = nullptr;
  std::mutex link_mutex_;
  std::mutex errors_mutex_;
  std::vector<std::string> errors_;
  int64_t next_id_ = 0;
};

OrcHost& host() {
  static OrcHost* instance = new OrcHost();  // never destroyed: kernels may outlive statics
  return *instance;
}

}  // namespace

LinkedKernel link_kernel_object(std::string_view object) {
  return host().link(object);
}

}  // namespace curricullm::jit
