#pragma once
// The arrow keys under HighGUI's Qt backend. Its image view is a QGraphicsView, which scrolls on
// the arrows and never passes them to waitKeyEx, and after a drag a slider of the controls window
// takes them and moves itself. An application-wide Qt event filter catches the arrows first (not
// in text or number fields, so the trackbars' value dialog keeps them) and queues them as Qt key
// codes (Qt::Key_Left..Key_Down, what panel_key() reads). Without Qt at build time it is inert.
#include <vector>

namespace physface {

/// Installs the filter on the running QApplication (HighGUI makes it with the first window);
/// false when there is none (another backend) or Qt was not found at build time.
bool install_qt_arrow_tap();

/// The arrows caught since the last call, oldest first.
std::vector<int> take_qt_arrows();

}  // namespace physface
