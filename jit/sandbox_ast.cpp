#include "jit/sandbox_ast.h"

#include <clang/AST/ASTConsumer.h>
#include <clang/AST/ASTContext.h>
#include <clang/AST/Attr.h>
#include <clang/AST/RecursiveASTVisitor.h>
#include <clang/Basic/Builtins.h>
#include <clang/Basic/SourceManager.h>
#include <clang/Frontend/CompilerInstance.h>
#include <clang/Lex/Lexer.h>
#include <clang/Lex/PPCallbacks.h>
#include <clang/Lex/Preprocessor.h>

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace curricullm::jit {

namespace {

constexpr int kMaxLoopBound = 64;
constexpr int64_t kMaxLocalBytes = 64 * 1024;
constexpr const char* kLoopForm = "'for (int i = <literal>; i < <literal <= 64>; ++i)'";

// Where the snippet is, and how to report at a location.
class Reporter {
 public:
  Reporter(clang::CompilerInstance& ci, SnippetRange range) : ci_(ci), range_(range) {
    id_ = ci.getDiagnostics().getCustomDiagID(clang::DiagnosticsEngine::Error, "%0");
  }
  bool in_snippet(clang::SourceLocation loc) const {
    if (loc.isInvalid()) return false;
    const clang::SourceManager& sm = ci_.getSourceManager();
    loc = sm.getExpansionLoc(loc);
    if (sm.getFileID(loc) != sm.getMainFileID()) return false;
    unsigned offset = sm.getFileOffset(loc);
    return offset >= range_.begin && offset < range_.end;
  }
  // One report per message and line: a rejected construct is named once, not at every use.
  void error(clang::SourceLocation loc, const std::string& message) const {
    const clang::SourceManager& sm = ci_.getSourceManager();
    unsigned line = loc.isValid() ? sm.getExpansionLineNumber(loc) : 0;
    if (!reported_.insert({message, line}).second) return;
    ci_.getDiagnostics().Report(loc, id_) << message;
  }
  clang::SourceLocation snippet_start() const {
    const clang::SourceManager& sm = ci_.getSourceManager();
    return sm.getLocForStartOfFile(sm.getMainFileID()).getLocWithOffset(range_.begin);
  }
  std::string text_of(clang::SourceRange r) const {
    return clang::Lexer::getSourceText(clang::CharSourceRange::getTokenRange(r),
                                       ci_.getSourceManager(), ci_.getLangOpts())
        .str();
  }

 private:
  clang::CompilerInstance& ci_;
  SnippetRange range_;
  unsigned id_ = 0;
  mutable std::set<std::pair<std::string, unsigned>> reported_;
};

// Preprocessor layer: macros could rewrite the trusted wrapper that follows the snippet, and
// pragmas can attach attributes or change code generation, so neither may appear.
class SandboxPreprocessorChecks : public clang::PPCallbacks {
 public:
  explicit SandboxPreprocessorChecks(std::shared_ptr<const Reporter> reporter)
      : reporter_(*reporter), owner_(std::move(reporter)) {}
  void MacroDefined(const clang::Token& name, const clang::MacroDirective*) override {
    if (reporter_.in_snippet(name.getLocation()))
      reporter_.error(name.getLocation(), "preprocessor macros (#define) are not allowed");
  }
  void MacroUndefined(const clang::Token& name, const clang::MacroDefinition&,
                      const clang::MacroDirective*) override {
    if (reporter_.in_snippet(name.getLocation()))
      reporter_.error(name.getLocation(), "#undef is not allowed");
  }
  void PragmaDirective(clang::SourceLocation loc, clang::PragmaIntroducerKind) override {
    if (reporter_.in_snippet(loc)) reporter_.error(loc, "#pragma is not allowed");
  }
  // Macros whose value changes from one compile to the next: the same snippet would give
  // different rewards a second apart, and the compile cache would keep whichever it saw first.
  void MacroExpands(const clang::Token& name, const clang::MacroDefinition&, clang::SourceRange,
                    const clang::MacroArgs*) override {
    static const std::set<std::string> changing = {"__TIME__", "__DATE__", "__TIMESTAMP__",
                                                   "__COUNTER__"};
    const clang::IdentifierInfo* id = name.getIdentifierInfo();
    if (id && changing.count(id->getName().str()) && reporter_.in_snippet(name.getLocation()))
      reporter_.error(name.getLocation(),
                      id->getName().str() +
                          " is not allowed: its value changes between compiles, so the same "
                          "reward code would give different rewards");
  }

 private:
  const Reporter& reporter_;
  std::shared_ptr<const Reporter> owner_;
};

bool is_pointerish(clang::QualType t) {
  return t->isAnyPointerType() || t->isMemberPointerType() || t->isNullPtrType() ||
         t->isBlockPointerType();
}

// Strips array dimensions: float[3][4] -> float.
clang::QualType element_type(const clang::ASTContext& ctx, clang::QualType t) {
  while (const clang::ArrayType* a = ctx.getAsArrayType(t)) t = a->getElementType();
  return t;
}

const std::set<std::string>& allowed_builtins() {
  static const std::set<std::string> names = {
      "__builtin_fabsf",    "__builtin_sqrtf",     "__builtin_expf",   "__builtin_logf",
      "__builtin_sinf",     "__builtin_cosf",      "__builtin_powf",   "__builtin_fminf",
      "__builtin_fmaxf",    "__builtin_copysignf", "__builtin_floorf", "__builtin_ceilf",
      "__builtin_roundf",   "__builtin_truncf",    "__builtin_isnan",  "__builtin_isinf",
      "__builtin_isfinite", "__builtin_huge_valf", "__builtin_inff",   "__builtin_expect"};
  return names;
}

// Attributes that neither place code nor change what it may do.
const std::set<std::string>& allowed_attributes() {
  static const std::set<std::string> names = {
      "unused", "maybe_unused", "nodiscard", "warn_unused_result", "always_inline", "noinline",
      "const",  "pure",         "likely",    "unlikely",           "fallthrough",   "deprecated"};
  return names;
}

struct Interval {
  int64_t lo = 0, hi = 0;  // inclusive
  bool empty = false;      // a loop variable of a loop that never runs
};

struct LoopVariable {
  const clang::VarDecl* var;
  Interval range;
  const clang::Expr* increment;  // the loop's own ++i, the one allowed modification
};

struct UserFunction {
  const clang::FunctionDecl* decl = nullptr;
  int64_t local_bytes = 0;
  std::vector<std::pair<const clang::FunctionDecl*, clang::SourceLocation>> calls;
};

class SandboxVisitor : public clang::RecursiveASTVisitor<SandboxVisitor> {
  using Base = clang::RecursiveASTVisitor<SandboxVisitor>;

 public:
  SandboxVisitor(clang::ASTContext& ctx, const Reporter& reporter, SandboxFindings& findings)
      : ctx_(ctx), sm_(ctx.getSourceManager()), reporter_(reporter), findings_(findings) {}

  bool shouldVisitTemplateInstantiations() const { return false; }
  bool shouldVisitImplicitCode() const { return false; }

  // ---- declarations --------------------------------------------------------------------------

  bool TraverseDecl(clang::Decl* d) {
    if (!d) return true;
    if (d->isInvalidDecl()) return true;  // clang already reported it
    if (llvm::isa<clang::TemplateDecl>(d)) {
      reporter_.error(d->getLocation(), "templates are not allowed");
      return true;
    }
    if (auto* r = llvm::dyn_cast<clang::CXXRecordDecl>(d)) {
      if (!r->isImplicit() && !r->isLambda()) {
        reporter_.error(d->getLocation(),
                        "defining types (struct, class, union) is not allowed; use local "
                        "variables and functions");
        return true;
      }
    }
    return Base::TraverseDecl(d);
  }

  bool VisitDecl(clang::Decl* d) {
    if (llvm::isa<clang::FileScopeAsmDecl>(d))
      reporter_.error(d->getLocation(), "inline assembly is not allowed");
    for (const clang::Attr* a : d->attrs()) check_attribute(a);
    return true;
  }

  bool TraverseFunctionDecl(clang::FunctionDecl* f) {
    if (f->isInvalidDecl()) return true;
    const clang::FunctionDecl* outer = current_function_;
    if (f->doesThisDeclarationHaveABody()) {
      current_function_ = f->getCanonicalDecl();
      functions_[current_function_].decl = f;
    }
    bool result = Base::TraverseFunctionDecl(f);
    current_function_ = outer;
    return result;
  }

  bool VisitFunctionDecl(clang::FunctionDecl* f) {
    if (f->isVariadic()) reporter_.error(f->getLocation(), "variadic functions are not allowed");
    clang::QualType ret = f->getReturnType();
    if (ret->isReferenceType() || is_pointerish(ret))
      reporter_.error(f->getLocation(), "functions must not return pointers or references");
    if (f->getNameAsString() == "reward_curriculum" &&
        f->getDeclContext()->getRedeclContext()->isTranslationUnit()) {
      has_reward_function_ = true;
      bool ok = ctx_.hasSameType(ret, ctx_.FloatTy) && f->getNumParams() == 1 &&
                is_const_state_ref(f->getParamDecl(0)->getType());
      if (!ok) {
        reporter_.error(f->getLocation(),
                        "reward_curriculum must be declared as 'float reward_curriculum(const "
                        "State& s)'");
        findings_.reward_function_reported = true;
      }
    }
    return true;
  }

  bool VisitVarDecl(clang::VarDecl* v) {
    clang::QualType t = v->getType();
    if (t->isVariablyModifiedType()) {
      reporter_.error(v->getLocation(), "variable-length arrays are not allowed");
      return true;
    }
    if (!check_value_type(v->getLocation(), t)) {
      rejected_variables_.insert(v);
      return true;
    }
    if (t->isReferenceType()) {
      if (!(llvm::isa<clang::ParmVarDecl>(v) && is_const_state_ref(t)))
        reporter_.error(v->getLocation(),
                        "references are not allowed (except 'const State&' parameters)");
      return true;
    }
    if (v->getTLSKind() != clang::VarDecl::TLS_None) {
      reporter_.error(v->getLocation(), "thread_local variables are not allowed");
      return true;
    }
    if (v->hasGlobalStorage() && !llvm::isa<clang::ParmVarDecl>(v)) {
      if (is_immutable_constant(v)) return true;
      if (v->isStaticLocal())
        reporter_.error(v->getLocation(),
                        "static variables are not allowed (they keep state between calls)");
      else if (v->hasExternalStorage())
        reporter_.error(v->getLocation(), "extern variables are not allowed");
      else
        reporter_.error(v->getLocation(),
                        "global variables are not allowed (only constants such as 'constexpr "
                        "float w = 0.2f;')");
      return true;
    }
    if (v->hasLocalStorage() && current_function_ && !t->isDependentType() &&
        !t->isIncompleteType())
      functions_[current_function_].local_bytes += ctx_.getTypeSizeInChars(t).getQuantity();
    return true;
  }

  bool VisitTypedefNameDecl(clang::TypedefNameDecl* d) {
    check_value_type(d->getLocation(), d->getUnderlyingType());
    return true;
  }

  // ---- statements ----------------------------------------------------------------------------

  bool VisitStmt(clang::Stmt* s) {
    if (llvm::isa<clang::GCCAsmStmt>(s) || llvm::isa<clang::MSAsmStmt>(s))
      reporter_.error(s->getBeginLoc(), "inline assembly is not allowed");
    else if (llvm::isa<clang::GotoStmt>(s) || llvm::isa<clang::IndirectGotoStmt>(s))
      reporter_.error(s->getBeginLoc(), "goto is not allowed");
    else if (llvm::isa<clang::LabelStmt>(s))
      reporter_.error(s->getBeginLoc(), "labels (goto targets) are not allowed");
    else if (llvm::isa<clang::WhileStmt>(s))
      reporter_.error(s->getBeginLoc(),
                      std::string("while loops are not allowed; use ") + kLoopForm);
    else if (llvm::isa<clang::DoStmt>(s))
      reporter_.error(s->getBeginLoc(),
                      std::string("do-while loops are not allowed; use ") + kLoopForm);
    else if (llvm::isa<clang::CXXForRangeStmt>(s))
      reporter_.error(s->getBeginLoc(),
                      std::string("range-based for loops are not allowed; use ") + kLoopForm);
    else if (llvm::isa<clang::CXXTryStmt>(s) || llvm::isa<clang::CXXThrowExpr>(s))
      reporter_.error(s->getBeginLoc(), "exceptions (throw, try) are not allowed");
    else if (llvm::isa<clang::CXXNewExpr>(s) || llvm::isa<clang::CXXDeleteExpr>(s))
      reporter_.error(s->getBeginLoc(), "new and delete are not allowed");
    else if (llvm::isa<clang::VAArgExpr>(s))
      reporter_.error(s->getBeginLoc(), "variadic arguments are not allowed");
    else if (auto* a = llvm::dyn_cast<clang::AttributedStmt>(s))
      for (const clang::Attr* attr : a->getAttrs()) check_attribute(attr);
    return true;
  }

  bool TraverseLambdaExpr(clang::LambdaExpr* e) {
    reporter_.error(e->getBeginLoc(), "lambdas are not allowed; define a function instead");
    return true;
  }

  bool TraverseForStmt(clang::ForStmt* s) {
    std::optional<LoopVariable> loop = canonical_loop(s);
    if (loop) loops_.push_back(*loop);
    bool result = Base::TraverseForStmt(s);
    if (loop) loops_.pop_back();
    return result;
  }

  // ---- expressions ---------------------------------------------------------------------------

  bool VisitExpr(clang::Expr* e) {
    if (e->containsErrors()) return true;
    if (auto* c = llvm::dyn_cast<clang::ExplicitCastExpr>(e)) {
      if (is_pointerish(c->getType()) || is_pointerish(c->getSubExpr()->getType()) ||
          c->getSubExpr()->getType()->isArrayType()) {
        reporter_.error(c->getBeginLoc(), "casts to or from pointers are not allowed");
        mark_reported(c);
        return true;
      }
      // A cast to a reference reinterprets memory (reinterpret_cast<double&>(f) = 1 writes
      // past f); reinterpret_cast and const_cast have no use in reward code at all.
      if (llvm::isa<clang::CXXReinterpretCastExpr>(c) || llvm::isa<clang::CXXConstCastExpr>(c) ||
          c->getTypeAsWritten()->isReferenceType()) {
        reporter_.error(c->getBeginLoc(),
                        "reinterpret_cast, const_cast and casts to references are not allowed");
        mark_reported(c);
        return true;
      }
    } else if (auto* u = llvm::dyn_cast<clang::UnaryOperator>(e)) {
      if (u->getOpcode() == clang::UO_AddrOf) {
        reporter_.error(u->getOperatorLoc(), "taking an address ('&') is not allowed");
        mark_reported(u);
        return true;
      }
      if (u->isIncrementDecrementOp()) check_loop_variable_write(u->getSubExpr(), u);
    } else if (auto* b = llvm::dyn_cast<clang::BinaryOperator>(e)) {
      if (b->isAssignmentOp()) check_loop_variable_write(b->getLHS(), b);
      check_integer_arithmetic(b);
    } else if (auto* a = llvm::dyn_cast<clang::ArraySubscriptExpr>(e)) {
      check_subscript(a);
    } else if (auto* call = llvm::dyn_cast<clang::CallExpr>(e)) {
      check_call(call);
    }
    if (auto* cast = llvm::dyn_cast<clang::CastExpr>(e);
        cast && cast->getCastKind() == clang::CK_FloatingToIntegral && !reported_.count(e)) {
      reporter_.error(e->getBeginLoc(),
                      "converting a floating-point value to an integer is not allowed (NaN and "
                      "out-of-range values have no defined result); keep it a float");
      mark_reported(e);
      return true;
    }
    if (is_pointerish(e->getType()) && !allowed_decays_.count(e) && !reported_.count(e) &&
        !uses_rejected_variable(e)) {
      reporter_.error(e->getBeginLoc(), "pointers are not allowed");
      mark_reported(e);  // once per pointer expression, not again for its parts
    }
    return true;
  }

  // ---- after the traversal -------------------------------------------------------------------

  void finish() {
    if (!has_reward_function_ && !findings_.reward_function_reported) {
      reporter_.error(reporter_.snippet_start(),
                      "the snippet must define 'float reward_curriculum(const State& s)'");
      findings_.reward_function_reported = true;
    }
    report_recursion();
    report_stack_use();
  }

 private:
  // A use of a variable whose declaration was already rejected (e.g. a pointer variable).
  bool uses_rejected_variable(const clang::Expr* e) const {
    auto* ref = llvm::dyn_cast<clang::DeclRefExpr>(e->IgnoreParenImpCasts());
    return ref && rejected_variables_.count(ref->getDecl());
  }

  void mark_reported(const clang::Stmt* s) {
    if (!s || !reported_.insert(s).second) return;
    for (const clang::Stmt* child : s->children()) mark_reported(child);
  }

  void check_attribute(const clang::Attr* a) {
    if (a->isImplicit()) return;
    if (llvm::isa<clang::AsmLabelAttr>(a)) {
      reporter_.error(a->getLocation(), "asm labels are not allowed");
      return;
    }
    std::string name = a->getSpelling();
    if (!allowed_attributes().count(name))
      reporter_.error(a->getLocation(), "attribute '" + name + "' is not allowed");
  }

  // Types a value may have: no pointers anywhere (arrays of pointers included), no vector or
  // complex types.
  bool check_value_type(clang::SourceLocation loc, clang::QualType t) {
    clang::QualType base = element_type(ctx_, t.getNonReferenceType());
    if (is_pointerish(base) || base->isFunctionPointerType()) {
      reporter_.error(loc, "pointers are not allowed");
      return false;
    }
    if (base->isVectorType()) {
      reporter_.error(loc, "vector types are not allowed");
      return false;
    }
    if (base->isAnyComplexType()) {
      reporter_.error(loc, "complex types are not allowed");
      return false;
    }
    return true;
  }

  bool is_const_state_ref(clang::QualType t) const {
    if (!t->isLValueReferenceType()) return false;
    clang::QualType pointee = t->getPointeeType();
    if (!pointee.isConstQualified()) return false;
    const clang::RecordDecl* r = pointee->getAsRecordDecl();
    // The generated State lives in the main file outside the snippet.
    return r && r->getName() == "State" && !reporter_.in_snippet(r->getLocation()) &&
           sm_.getFileID(sm_.getExpansionLoc(r->getLocation())) == sm_.getMainFileID();
  }

  bool is_immutable_constant(const clang::VarDecl* v) const {
    clang::QualType t = v->getType();
    bool immutable =
        t.isConstQualified() || v->isConstexpr() || element_type(ctx_, t).isConstQualified();
    if (!immutable || v->hasExternalStorage() || !v->hasInit()) return false;
    if (!element_type(ctx_, t)->isArithmeticType()) return false;
    return v->getInit()->isConstantInitializer(ctx_, /*ForRef=*/false);
  }

  // `for (int i = <lit>; i < <lit <= 64>; ++i)`; reports and returns nullopt otherwise.
  std::optional<LoopVariable> canonical_loop(clang::ForStmt* s) {
    auto fail = [&](const std::string& why) -> std::optional<LoopVariable> {
      reporter_.error(s->getForLoc(), why);
      return std::nullopt;
    };
    std::string shape = std::string("only loops of the form ") + kLoopForm + " are allowed";
    auto* init = llvm::dyn_cast_or_null<clang::DeclStmt>(s->getInit());
    if (!init || !init->isSingleDecl()) return fail(shape);
    auto* var = llvm::dyn_cast<clang::VarDecl>(init->getSingleDecl());
    if (!var || !ctx_.hasSameType(var->getType(), ctx_.IntTy) || !var->getInit())
      return fail(shape);
    std::optional<int64_t> lo = integer_literal(var->getInit());
    auto* cond = llvm::dyn_cast_or_null<clang::BinaryOperator>(s->getCond());
    if (!lo || !cond || cond->getOpcode() != clang::BO_LT || !refers_to(cond->getLHS(), var))
      return fail(shape);
    std::optional<int64_t> hi = integer_literal(cond->getRHS());
    if (!hi) return fail(shape);
    auto* inc = llvm::dyn_cast_or_null<clang::UnaryOperator>(s->getInc());
    if (!inc || !inc->isIncrementOp() || !refers_to(inc->getSubExpr(), var)) return fail(shape);
    if (*hi > kMaxLoopBound)
      return fail("loop bound " + std::to_string(*hi) + " is larger than " +
                  std::to_string(kMaxLoopBound) + " (" + shape + ")");
    Interval range{*lo, *hi - 1, *lo >= *hi};
    return LoopVariable{var, range, inc};
  }

  // Integer operations that can trap or have no defined result at run time are refused: a
  // division or remainder needs a constant divisor >= 1 (a variable one can be 0, and -1 traps on
  // INT_MIN), a shift a constant count in [0, width). Signed overflow is defined instead: JIT
  // and AOT twins both compile with -fwrapv.
  void check_integer_arithmetic(const clang::BinaryOperator* b) {
    const clang::BinaryOperatorKind op = b->getOpcode();
    const bool divide = op == clang::BO_Div || op == clang::BO_Rem || op == clang::BO_DivAssign ||
                        op == clang::BO_RemAssign;
    const bool shift = op == clang::BO_Shl || op == clang::BO_Shr || op == clang::BO_ShlAssign ||
                       op == clang::BO_ShrAssign;
    if (!divide && !shift) return;
    const clang::QualType lhs = b->getLHS()->getType(), rhs = b->getRHS()->getType();
    if (!(lhs->isIntegerType() && rhs->isIntegerType())) return;  // float division is defined
    if (b->getRHS()->isValueDependent()) return;
    clang::Expr::EvalResult value;
    const bool constant = b->getRHS()->EvaluateAsInt(value, ctx_);
    if (divide && (!constant || value.Val.getInt().getSExtValue() < 1)) {
      reporter_.error(
          b->getOperatorLoc(),
          std::string("integer ") +
              (op == clang::BO_Rem || op == clang::BO_RemAssign ? "remainder" : "division") +
              " needs a constant divisor >= 1 (a variable one can be 0 and stop the "
              "run); divide floats instead");
      mark_reported(b);
    } else if (shift) {
      const int64_t width = static_cast<int64_t>(ctx_.getTypeSize(b->getLHS()->getType()));
      if (!constant || value.Val.getInt().getSExtValue() < 0 ||
          value.Val.getInt().getSExtValue() >= width) {
        reporter_.error(b->getOperatorLoc(), "a shift needs a constant count in [0, " +
                                                 std::to_string(width) +
                                                 ") (other counts have no defined result)");
        mark_reported(b);
      }
    }
  }

  std::optional<int64_t> integer_literal(const clang::Expr* e) const {
    e = e->IgnoreParenImpCasts();
    bool negative = false;
    if (auto* u = llvm::dyn_cast<clang::UnaryOperator>(e); u && u->getOpcode() == clang::UO_Minus) {
      negative = true;
      e = u->getSubExpr()->IgnoreParenImpCasts();
    }
    auto* lit = llvm::dyn_cast<clang::IntegerLiteral>(e);
    if (!lit) return std::nullopt;
    int64_t v = static_cast<int64_t>(lit->getValue().getLimitedValue(1 << 30));
    return negative ? -v : v;
  }

  static bool refers_to(const clang::Expr* e, const clang::VarDecl* var) {
    auto* ref = llvm::dyn_cast<clang::DeclRefExpr>(e->IgnoreParenImpCasts());
    return ref && ref->getDecl() == var;
  }

  void check_loop_variable_write(const clang::Expr* target, const clang::Expr* write) {
    for (const LoopVariable& loop : loops_) {
      if (write == loop.increment) continue;
      if (refers_to(target, loop.var))
        reporter_.error(write->getBeginLoc(), "the loop variable '" + loop.var->getNameAsString() +
                                                  "' must not be modified in the loop body");
    }
  }

  // The values an index expression can take, if provable.
  std::optional<Interval> range_of(const clang::Expr* e) const {
    e = e->IgnoreParenImpCasts();
    if (e->isValueDependent()) return std::nullopt;
    if (std::optional<llvm::APSInt> v = e->getIntegerConstantExpr(ctx_)) {
      int64_t x = v->getExtValue();
      return Interval{x, x, false};
    }
    if (auto* ref = llvm::dyn_cast<clang::DeclRefExpr>(e)) {
      for (const LoopVariable& loop : loops_)
        if (ref->getDecl() == loop.var) return loop.range;
      return std::nullopt;
    }
    auto* b = llvm::dyn_cast<clang::BinaryOperator>(e);
    if (!b) return std::nullopt;
    std::optional<Interval> l = range_of(b->getLHS()), r = range_of(b->getRHS());
    if (!l || !r) return std::nullopt;
    if (l->empty || r->empty) return Interval{0, 0, true};
    switch (b->getOpcode()) {
      case clang::BO_Add:
        return Interval{l->lo + r->lo, l->hi + r->hi, false};
      case clang::BO_Sub:
        return Interval{l->lo - r->hi, l->hi - r->lo, false};
      case clang::BO_Mul: {
        int64_t c[4] = {l->lo * r->lo, l->lo * r->hi, l->hi * r->lo, l->hi * r->hi};
        return Interval{*std::min_element(c, c + 4), *std::max_element(c, c + 4), false};
      }
      case clang::BO_Div:
        if (r->lo != r->hi || r->lo <= 0 || l->lo < 0) return std::nullopt;
        return Interval{l->lo / r->lo, l->hi / r->lo, false};
      case clang::BO_Rem:
        if (r->lo != r->hi || r->lo <= 0 || l->lo < 0) return std::nullopt;
        return Interval{0, std::min(l->hi, r->lo - 1), false};
      default:
        return std::nullopt;
    }
  }

  void check_subscript(const clang::ArraySubscriptExpr* a) {
    auto* decay = llvm::dyn_cast<clang::ImplicitCastExpr>(a->getBase()->IgnoreParens());
    if (!decay || decay->getCastKind() != clang::CK_ArrayToPointerDecay) return;  // pointer
    const clang::ConstantArrayType* array =
        ctx_.getAsConstantArrayType(decay->getSubExpr()->getType());
    if (!array) return;
    allowed_decays_.insert(a->getBase());
    allowed_decays_.insert(decay);
    int64_t size = static_cast<int64_t>(array->getSize().getZExtValue());
    std::string name = reporter_.text_of(decay->getSubExpr()->getSourceRange());
    std::string index = reporter_.text_of(a->getIdx()->getSourceRange());
    std::optional<Interval> range = range_of(a->getIdx());
    if (!range) {
      reporter_.error(a->getIdx()->getBeginLoc(),
                      "array index '" + index +
                          "' must be a constant or a loop variable (optionally combined with "
                          "constants), so that it provably stays inside '" +
                          name + "' (" + std::to_string(size) + " elements)");
      return;
    }
    if (range->empty) return;
    if (range->lo < 0 || range->hi >= size) {
      int64_t bad = range->lo < 0 ? range->lo : range->hi;
      reporter_.error(a->getIdx()->getBeginLoc(), "array index '" + index + "' can be " +
                                                      std::to_string(bad) +
                                                      ", out of bounds for '" + name + "' (" +
                                                      std::to_string(size) + " elements)");
    }
  }

  void check_call(const clang::CallExpr* call) {
    const clang::Expr* callee_expr = call->getCallee()->IgnoreParens();
    if (auto* c = llvm::dyn_cast<clang::ImplicitCastExpr>(callee_expr);
        c && (c->getCastKind() == clang::CK_FunctionToPointerDecay ||
              c->getCastKind() == clang::CK_BuiltinFnToFnPtr)) {
      allowed_decays_.insert(call->getCallee());
      allowed_decays_.insert(c);
    }
    const clang::FunctionDecl* callee = call->getDirectCallee();
    if (!callee) {
      reporter_.error(call->getBeginLoc(), "indirect calls are not allowed");
      mark_reported(call->getCallee());
      return;
    }
    std::string name = callee->getNameAsString();
    const clang::FunctionDecl* definition = callee->getDefinition();
    if (definition && reporter_.in_snippet(definition->getLocation())) {
      if (current_function_)
        functions_[current_function_].calls.push_back(
            {definition->getCanonicalDecl(), call->getBeginLoc()});
      return;
    }
    if (declared_in_api_header(callee)) return;
    unsigned builtin = callee->getBuiltinID();
    if (builtin != 0 && !ctx_.BuiltinInfo.isPredefinedLibFunction(builtin)) {
      if (!allowed_builtins().count(name))
        reporter_.error(call->getBeginLoc(), "builtin '" + name + "' is not allowed");
      return;
    }
    reporter_.error(call->getBeginLoc(), "call to '" + name +
                                             "', which is neither a reward API function nor "
                                             "defined in the snippet");
  }

  bool declared_in_api_header(const clang::FunctionDecl* f) const {
    for (const clang::FunctionDecl* r : f->redecls()) {
      clang::SourceLocation loc = r->getLocation();
      if (loc.isInvalid()) continue;
      loc = sm_.getExpansionLoc(loc);
      if (sm_.getFileID(loc) != sm_.getMainFileID() && sm_.isWrittenInBuiltinFile(loc) == false)
        return true;
    }
    // Template specialisations of API helpers (sum<12>) point at the header's template.
    if (const clang::FunctionDecl* pattern = f->getTemplateInstantiationPattern())
      if (pattern != f) return declared_in_api_header(pattern);
    return false;
  }

  void report_recursion() {
    for (auto& [fn, info] : functions_) {
      std::set<std::pair<const clang::FunctionDecl*, const clang::FunctionDecl*>> seen;
      for (auto& [callee, loc] : info.calls) {
        if (!seen.insert({fn, callee}).second) continue;
        if (!reaches(callee, fn)) continue;
        std::string caller = fn->getNameAsString(), target = callee->getNameAsString();
        if (callee == fn)
          reporter_.error(loc, "recursion is not allowed ('" + caller + "' calls itself)");
        else
          reporter_.error(loc, "recursion is not allowed ('" + caller + "' calls '" + target +
                                   "', which calls back into '" + caller + "')");
      }
    }
  }

  // Without recursion no call chain needs more stack than all locals of the snippet together;
  // bounding that total bounds the stack a kernel can use on any thread.
  void report_stack_use() {
    int64_t total = 0;
    const UserFunction* largest = nullptr;
    for (auto& [fn, info] : functions_) {
      total += info.local_bytes;
      if (info.decl && (!largest || info.local_bytes > largest->local_bytes)) largest = &info;
    }
    if (total > kMaxLocalBytes && largest)
      reporter_.error(largest->decl->getLocation(),
                      "the snippet's local variables need " + std::to_string(total) +
                          " bytes of stack (limit " + std::to_string(kMaxLocalBytes) +
                          "), most of them in '" + largest->decl->getNameAsString() + "'");
  }

  bool reaches(const clang::FunctionDecl* from, const clang::FunctionDecl* to) const {
    std::set<const clang::FunctionDecl*> visited;
    std::vector<const clang::FunctionDecl*> stack = {from};
    while (!stack.empty()) {
      const clang::FunctionDecl* f = stack.back();
      stack.pop_back();
      if (f == to) return true;
      if (!visited.insert(f).second) continue;
      auto it = functions_.find(f);
      if (it == functions_.end()) continue;
      for (auto& call : it->second.calls) stack.push_back(call.first);
    }
    return false;
  }

  clang::ASTContext& ctx_;
  const clang::SourceManager& sm_;
  const Reporter& reporter_;
  SandboxFindings& findings_;
  std::vector<LoopVariable> loops_;
  std::set<const clang::Stmt*> allowed_decays_, reported_;
  std::set<const clang::Decl*> rejected_variables_;
  std::map<const clang::FunctionDecl*, UserFunction> functions_;
  const clang::FunctionDecl* current_function_ = nullptr;
  bool has_reward_function_ = false;
};

class SandboxConsumer : public clang::ASTConsumer {
 public:
  SandboxConsumer(std::shared_ptr<const Reporter> reporter, SandboxFindings& findings)
      : reporter_(std::move(reporter)), findings_(findings) {}

  void HandleTranslationUnit(clang::ASTContext& ctx) override {
    SandboxVisitor visitor(ctx, *reporter_, findings_);
    for (clang::Decl* d : ctx.getTranslationUnitDecl()->decls())
      if (reporter_->in_snippet(d->getLocation()) || reporter_->in_snippet(d->getBeginLoc()))
        visitor.TraverseDecl(d);
    visitor.finish();
  }

 private:
  std::shared_ptr<const Reporter> reporter_;
  SandboxFindings& findings_;
};

}  // namespace

std::unique_ptr<clang::ASTConsumer> make_sandbox_checker(clang::CompilerInstance& ci,
                                                         SnippetRange range,
                                                         SandboxFindings& findings) {
  auto reporter = std::make_shared<const Reporter>(ci, range);
  ci.getPreprocessor().addPPCallbacks(std::make_unique<SandboxPreprocessorChecks>(reporter));
  return std::make_unique<SandboxConsumer>(reporter, findings);
}

}  // namespace curricullm::jit
