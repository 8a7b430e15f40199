// libc's own open/close/ioctl/mmap/... (dlsym RTLD_NEXT), for forwarding what is not the
// emulated device and for the fake's own needs: the fake never calls the interposed names.
// Threads: any (resolved once, thread-safe static initialisation).
#pragma once

#include <poll.h>
#include <sys/select.h>
#include <sys/stat.h>
#include <sys/types.h>

#include <cstddef>

namespace cdpr::test::fake_uvc::real {

int open(const char* path, int flags, mode_t mode);
int openat(int dirfd, const char* path, int flags, mode_t mode);
int close(int fd);
int ioctl(int fd, unsigned long request, void* arg);
void* mmap(void* addr, std::size_t length, int prot, int flags, int fd, off_t offset);
int munmap(void* addr, std::size_t length);
int poll(pollfd* fds, nfds_t n, int timeout_ms);
int select(int n, fd_set* r, fd_set* w, fd_set* e, timeval* timeout);
ssize_t read(int fd, void* buf, std::size_t count);
int stat(const char* path, struct stat* st);

}  // namespace cdpr::test::fake_uvc::real
