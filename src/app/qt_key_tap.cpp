#include "app/qt_key_tap.h"

#ifdef PHYSFACE_QT_KEYS
#include <QAbstractSpinBox>
#include <QCoreApplication>
#include <QEvent>
#include <QKeyEvent>
#include <QLineEdit>
#include <QObject>
#endif

namespace physface {

#ifdef PHYSFACE_QT_KEYS
namespace {

std::vector<int> g_arrows;

class ArrowTap : public QObject {
 public:
  bool eventFilter(QObject* target, QEvent* event) override {
    if (event->type() != QEvent::KeyPress) return false;
    // a field being typed in keeps its arrows (the trackbars' "New value" dialog)
    if (qobject_cast<QLineEdit*>(target) || qobject_cast<QAbstractSpinBox*>(target)) return false;
    const int key = static_cast<QKeyEvent*>(event)->key();
    if (key != Qt::Key_Left && key != Qt::Key_Right && key != Qt::Key_Up && key != Qt::Key_Down) return false;
    g_arrows.push_back(key);
    return true;  // neither the view's scroll nor a slider sees it
  }
};

}  // namespace

bool install_qt_arrow_tap() {
  QCoreApplication* app = QCoreApplication::instance();
  if (!app) return false;
  static ArrowTap* tap = nullptr;
  if (!tap) {
    tap = new ArrowTap;
    app->installEventFilter(tap);
  }
  return true;
}

std::vector<int> take_qt_arrows() {
  std::vector<int> out;
  out.swap(g_arrows);
  return out;
}
#else
bool install_qt_arrow_tap() { return false; }
std::vector<int> take_qt_arrows() { return {}; }
#endif

}  // namespace physface
